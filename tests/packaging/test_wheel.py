"""The wheel built from the repository is self-contained.

It is built from a copy of the checkout (so that no stale ``build/`` folder of the checkout leaks into it),
installed into a fresh virtual environment that sees the test interpreter's dependencies but not the
checkout, and run from a directory outside the checkout: it must carry every module and data file and
reproduce the checkout's solve of the suspension benchmark.
"""

import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from dynopt_lite.cli import EXIT_UNVERIFIED

ROOT = Path(__file__).resolve().parents[2]
SOLVE = ["solve", "suspension", "--formulation", "cd", "--nodes", "201", "--json"]
COPY_IGNORE = shutil.ignore_patterns(
    ".git",
    ".venv*",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".pytest_cache",
    ".ipynb_checkpoints",
    "out",
    ".ruff_cache",
)

pytestmark = pytest.mark.slow


def _run(argv, expected=(0,), **kwargs):
    """Run a command; an exit status outside ``expected`` fails and shows its output."""
    result = subprocess.run(argv, capture_output=True, text=True, timeout=600, **kwargs)
    assert result.returncode in expected, f"{argv} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}"
    return result


def _environment_without_checkout():
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    return env


def _dependency_directories() -> list[str]:
    """The test interpreter's site-packages directories (those added by .pth files included). One may
    lie inside the checkout (CI's venv does): a site-packages directory holds no source of the
    checkout, and its editable-install .pth file is not run when the directory is appended by a .pth
    line."""
    found = []
    for entry in [*sysconfig.get_paths().values(), *sys.path]:
        path = Path(entry)
        if path.name in ("site-packages", "dist-packages") and path.is_dir() and entry not in found:
            found.append(entry)
    return found


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    source = tmp_path_factory.mktemp("source") / "dynopt_lite"
    shutil.copytree(ROOT, source, ignore=COPY_IGNORE)
    out = tmp_path_factory.mktemp("wheelhouse")
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "--quiet",
            "-w",
            str(out),
            str(source),
        ],
        env=_environment_without_checkout(),
    )
    wheels = sorted(out.glob("dynopt_lite-*.whl"))
    assert len(wheels) == 1, f"expected one wheel, found {wheels}"
    return wheels[0]


@pytest.fixture(scope="module")
def environment(tmp_path_factory, wheel) -> dict:
    """A fresh venv with the wheel installed. The dependencies come from the test interpreter's
    site-packages, appended by a .pth file: a .pth line adds a directory without running that
    directory's own .pth files, so an editable install of the checkout stays invisible."""
    base = tmp_path_factory.mktemp("installed")
    venv = base / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    bin_dir = venv / ("Scripts" if os.name == "nt" else "bin")
    python = bin_dir / ("python.exe" if os.name == "nt" else "python")
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    (site / "zz_test_dependencies.pth").write_text("".join(f"{path}\n" for path in _dependency_directories()))
    # --ignore-installed: the dependency directories may hold an install of the checkout, which pip must
    # neither uninstall nor mistake for this one
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "--no-deps",
            "--no-index",
            "--ignore-installed",
            "--quiet",
            str(wheel),
        ],
        env=_environment_without_checkout(),
    )
    outside = base / "elsewhere"
    outside.mkdir()
    return {
        "python": python,
        "script": bin_dir / "dynopt-lite",
        "base": base,
        "cwd": outside,
        "env": _environment_without_checkout(),
    }


def test_wheel_carries_every_module_data_file_and_the_license(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {p.relative_to(ROOT).as_posix() for p in (ROOT / "dynopt_lite").rglob("*.py")}
    data = {"dynopt_lite/data/" + p.name for p in (ROOT / "data").iterdir() if p.suffix in (".json", ".py")}
    assert modules <= names, f"modules missing from the wheel: {sorted(modules - names)}"
    assert data <= names, f"data files missing from the wheel: {sorted(data - names)}"
    assert any(name.endswith(".dist-info/licenses/LICENSE") for name in names)


def test_installed_package_is_the_wheel_and_reads_its_own_data(environment):
    probe = (
        "import json, dynopt_lite, dynopt_lite.datafiles as d; "
        "print(json.dumps([dynopt_lite.__file__, str(d.data_directory()), "
        "sorted(d.load_data('suspension_5dof'))]))"
    )
    result = _run([str(environment["python"]), "-c", probe], cwd=environment["cwd"], env=environment["env"])
    package_file, data_directory, keys = json.loads(result.stdout)
    base = environment["base"].resolve()
    assert Path(package_file).resolve().is_relative_to(base), package_file
    assert Path(data_directory).resolve().is_relative_to(base), data_directory
    assert not Path(package_file).resolve().is_relative_to(ROOT)
    assert "parameters" in keys and "design_variables" in keys


def test_installed_command_reproduces_the_checkout_solve(environment):
    """The same command from the wheel and from the checkout: the same row. At 201 points CD's
    re-simulation exceeds a limit by more than the verification tolerance, so both may exit with the
    documented status 3 (solved, not verified): the installed one must say the same as the checkout."""
    solved = (0, EXIT_UNVERIFIED)
    run = _run([str(environment["script"]), *SOLVE], solved, cwd=environment["cwd"], env=environment["env"])
    installed = json.loads(run.stdout)
    checkout_env = dict(os.environ, PYTHONPATH=str(ROOT))
    reference = _run([sys.executable, "-m", "dynopt_lite", *SOLVE], solved, cwd=ROOT, env=checkout_env)
    checkout = json.loads(reference.stdout)
    assert run.returncode == reference.returncode
    assert installed["verified"] == checkout["verified"]
    assert installed["success"] is True and installed["status"] == checkout["status"]
    assert (installed["problem"], installed["formulation"], installed["nodes"]) == ("suspension", "cd", 201)
    assert math.isfinite(installed["cost"]) and installed["cost"] > 0
    assert set(installed["design"]) == {"k1", "c1", "k2", "c2", "k3", "c3"}
    assert installed["verification"]["peak_seat_acceleration"] > 0
    assert installed["cost"] == pytest.approx(checkout["cost"], rel=1e-6)
    for name, value in checkout["design"].items():
        assert installed["design"][name] == pytest.approx(value, rel=1e-6), name
