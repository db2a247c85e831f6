"""Repository conventions: the README's commands, CI script, notebooks stored clean, a self-contained
repository (no reference to a path outside it, a LICENSE) and the package layout of pyproject.toml."""

import json
import os
import re
import subprocess
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: A reference to the project's sibling folders or to an absolute path of the authoring machine (the
#: pattern is written so that it does not match itself).
OUTSIDE_REFERENCE = re.compile(rb"\.\./shared|/w[o]rk/")
UNTRACKED_PARTS = {".git", "__pycache__", ".pytest_cache", ".ipynb_checkpoints", ".ruff_cache", "build", "dist", "out"}


def repository_files() -> list[Path]:
    """The files git tracks; without git metadata (an exported tree), every file outside the
    ignored folders."""
    if (ROOT / ".git").exists():
        listing = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
        return [ROOT / name for name in listing.decode().split("\0") if name]
    return [
        Path(folder) / name
        for folder, _, names in os.walk(ROOT)
        for name in names
        if not any(
            part in UNTRACKED_PARTS or part.startswith(".venv") or part.endswith(".egg-info")
            for part in Path(folder).relative_to(ROOT).parts
        )
    ]


def quickstart_commands():
    text = (ROOT / "README.md").read_text()
    match = re.search(r"## Quickstart\s*\n+```bash\n(.*?)```", text, re.S)
    assert match, "README needs a 'Quickstart' heading followed by a bash block"
    return [line for line in match.group(1).splitlines() if line.strip()]


def test_quickstart_has_exactly_two_commands():
    commands = quickstart_commands()
    assert len(commands) == 2
    assert commands[0].startswith("pip install -e .")
    assert "pytest" in commands[1] and "[test]" in commands[1]


#: what .ci/run may export before the README's test command: nothing that changes what runs or computes
HARMLESS_VARIABLES = {"CI", "PIP_DISABLE_PIP_VERSION_CHECK", "MPLBACKEND"}


def test_ci_runs_the_readme_test_command_in_a_fresh_venv():
    script = (ROOT / ".ci" / "run").read_text()
    lines = script.splitlines()
    assert quickstart_commands()[1] in lines  # the README's line, character for character
    assert "python3 -m venv" in script
    assert "-eq 5" in script and "echo 1" in script.split("-eq 5", 1)[1].split("fi", 1)[0]


def test_ci_sets_nothing_before_the_readme_command_that_changes_the_run():
    """Before the README's test command .ci/run exports only variables that change no result, and
    prefixes no command with an assignment: CI tests what a student runs."""
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    before = lines[: lines.index(quickstart_commands()[1])]
    for line in before:
        code = line.split("#", 1)[0].strip()
        if code.startswith("export "):
            names = {word.split("=", 1)[0] for word in code.split()[1:]}
            assert names <= HARMLESS_VARIABLES, f".ci/run exports {names - HARMLESS_VARIABLES} before the test command"
        assert not re.match(r"^(DYNOPT_LITE_\w+|OPENBLAS_\w+|OMP_\w+|MKL_\w+)=", code), line
    assert not any("DYNOPT_LITE" in line or "OPENBLAS" in line for line in before if not line.lstrip().startswith("#"))


def test_notebooks_are_stored_without_outputs():
    notebooks = sorted((ROOT / "lessons").rglob("*.ipynb"))
    for path in notebooks:
        if ".ipynb_checkpoints" in path.parts:
            continue
        nb = json.loads(path.read_text())
        for cell in nb["cells"]:
            if cell["cell_type"] == "code":
                assert not cell.get("outputs"), f"{path.name} has stored outputs"
                assert cell.get("execution_count") is None, f"{path.name} has execution counts"


def test_readme_python_examples_run():
    """Every ```python block of the README runs as written (a user copies them first)."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "the README shows how to use the library from Python"
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})


def test_no_file_refers_to_a_path_outside_the_repository():
    offenders = []
    for path in repository_files():
        if not path.is_file():
            continue
        for number, line in enumerate(path.read_bytes().splitlines(), start=1):
            if OUTSIDE_REFERENCE.search(line):
                offenders.append(f"{path.relative_to(ROOT)}:{number}: {line.decode(errors='replace').strip()[:100]}")
    assert not offenders, "references outside the repository:\n" + "\n".join(offenders)


def test_outside_reference_pattern_catches_both_kinds():
    assert OUTSIDE_REFERENCE.search(b"see .." + b"/shared/benchmarks/x.md")
    assert OUTSIDE_REFERENCE.search(b"see /" + b"work/shared/x.md")
    assert not OUTSIDE_REFERENCE.search(b"see docs/suspension_5dof.md and a network/ folder")


def test_license_exists_and_matches_pyproject():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the dynopt_lite authors" in text
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"] == "MIT"


def test_pyproject_lists_every_package_and_maps_data():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(path.parent.relative_to(ROOT).parts) for path in (ROOT / "dynopt_lite").rglob("__init__.py")}
    assert found | {"dynopt_lite.data"} == set(setuptools["packages"])
    assert setuptools["package-dir"] == {"dynopt_lite.data": "data"}
    assert (ROOT / "data" / "__init__.py").is_file()


def test_ci_lints_and_checks_the_format_after_installing():
    script = (ROOT / ".ci" / "run").read_text().splitlines()
    install = script.index(quickstart_commands()[1])
    assert any(line.startswith("ruff check .") for line in script[install:])
    assert any(line.startswith("ruff format --check .") for line in script[install:])


#: The line that stamps a measurement in benchmarks/README.md: the commit and the date it ran at.
MEASUREMENT_STAMP = re.compile(r"^Measured at commits? [0-9a-f]{7,40}\b.*\(\d{4}-\d{2}-\d{2}")
TABLE_SEPARATOR = re.compile(r"^\|(\s*:?-+:?\s*\|)+\s*$")


def unstamped_tables(text: str) -> list[str]:
    """The Markdown tables of ``text`` (outside fenced code) with no stamp line between the heading
    before them and the table, each as ``"line N: heading"``."""
    lines, fenced, heading, since_heading, missing = text.splitlines(), False, "(no heading)", [], []
    for number, line in enumerate(lines, 1):
        if line.startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            continue
        if line.startswith("#"):
            heading, since_heading = line, []
            continue
        is_table = line.startswith("|") and number < len(lines) and TABLE_SEPARATOR.match(lines[number])
        if is_table and not (since_heading and since_heading[-1].startswith("|")):
            if not any(MEASUREMENT_STAMP.match(previous) for previous in since_heading):
                missing.append(f"line {number}: {heading}")
        since_heading.append(line)
    return missing


def test_unstamped_tables_finds_a_table_without_its_commit():
    stamped = "## A\n\nMeasured at commit abc1234 (2026-12-18), by `python benchmarks/x.py`:\n\n| a |\n|---|\n| 1 |\n"
    assert unstamped_tables(stamped) == []
    assert unstamped_tables("## B\n\ntext\n\n| a |\n|---|\n| 1 |\n") == ["line 5: ## B"]
    assert unstamped_tables(stamped + "\n## C\n\n| b |\n|---|\n") == ["line 11: ## C"]
    assert unstamped_tables("## D\n\n```\n| a |\n|---|\n```\n") == []


def test_every_benchmark_table_names_the_commit_it_was_measured_at():
    missing = unstamped_tables((ROOT / "benchmarks" / "README.md").read_text())
    assert not missing, "tables of benchmarks/README.md without a 'Measured at commit' line:\n" + "\n".join(missing)


def test_no_import_cycle_in_the_package():
    """The module-level imports of dynopt_lite (``from . import``, ``from .x import``, ``import
    dynopt_lite.x``; not those inside functions) form no cycle."""
    import ast

    package = ROOT / "dynopt_lite"
    modules = {}
    for path in package.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        modules[name] = path

    def imported(name, path):
        tree = ast.parse(path.read_text())
        base = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in tree.body:
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    anchor = base.rsplit(".", node.level - 1)[0] if node.level > 1 else base
                    target = f"{anchor}.{node.module}" if node.module else anchor
                else:
                    target = node.module or ""
                # a name that is a submodule depends on that submodule, another name on the module
                submodules = [f"{target}.{alias.name}" for alias in node.names]
                candidates = [c for c in submodules if c in modules]
                if len(candidates) < len(submodules):
                    candidates.append(target)
            elif isinstance(node, ast.Import):
                candidates = [alias.name for alias in node.names]
            else:
                continue
            found.update(c for c in candidates if c in modules and c != name)
        return found

    graph = {name: imported(name, path) for name, path in modules.items()}
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycle = stack[stack.index(nxt) :] + [nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node)
