"""A real-browser test of the lessons' widgets: JupyterLab served on 127.0.0.1, headless Chromium
(Debian's package, ``apt-get install chromium``) driven by Playwright.

Two lessons are opened, each a copy run from JupyterLab's Run menu with ``DYNOPT_LITE_FAST=1`` in
the server's environment, and every cell must run without a traceback:

* lesson 09 (the suspension design, an example lesson): the bump-height slider of the re-solving
  panel is moved with the keyboard (an arrow key on the focused slider handle, as a user would); the
  panel must show a new optimum: the readout and the peak seat acceleration change, and the re-solve
  succeeds;
* lesson 07 (a method lesson): the omega h slider of the stability panel is moved one step with the
  keyboard, then set to 2.1 by typing into its readout; the status must follow, and at 2.1 name CD,
  the explicit central-difference method, as unstable.

The browser is ``DYNOPT_LITE_CHROMIUM`` when set, else ``chromium`` (or ``chromium-browser``) on the
PATH, else a Chromium that Playwright installed. Without one the tests skip, with a line saying how to
get one; with ``DYNOPT_LITE_REQUIRE_BROWSER=1`` (CI's browser step) they fail instead. The server runs in
its own process group, which the fixture's finalizer stops, with the kernel it started; the test then checks that no
process it started is left.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LESSON = ROOT / "lessons" / "09_suspension_design.ipynb"
METHOD_LESSON = ROOT / "lessons" / "07_second_order_formulations_ii.ipynb"
BROWSER_HINT = (
    "apt-get install chromium on Debian/Ubuntu, python -m playwright install chromium elsewhere, "
    "or set DYNOPT_LITE_CHROMIUM to a Chromium executable"
)
SERVER_START_TIMEOUT = 60.0  # s
RUN_ALL_TIMEOUT = 150.0  # s, the lesson in fast mode and the panel's first solve
RESOLVE_TIMEOUT = 60.0  # s, one re-solve after the slider moved
PEAK = re.compile(r"peak seat acceleration\s*([-+0-9.eE]+)")

# JupyterLab user settings for the test: every cell attached to the page, no news or update checks
LAB_SETTINGS = {
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {
        "fetchNews": "false",
        "checkForUpdates": False,
        "doNotDisturbMode": True,
    },
}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _processes_mentioning(marker: str) -> list[int]:
    """Process ids whose command line contains ``marker`` (a path unique to this test run)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if marker in cmdline:
                pids.append(int(entry.name))
    return pids


def _children_of(pid: int) -> set[int]:
    """Live descendants of ``pid`` (from /proc; zombies excluded)."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if fields[0] != "Z":
                parents[int(entry.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def lesson_copy(target: Path, lesson: Path = LESSON, panel: str = "suspension_panel(") -> Path:
    """Copy ``lesson`` to ``target`` (the server edits and checkpoints only the copy)."""
    assert panel in lesson.read_text(), f"{lesson.name} no longer shows {panel}...): update this test"
    path = target / lesson.name
    shutil.copyfile(lesson, path)
    return path


def _request(url: str, method: str = "GET", token: str = "", timeout: float = 5.0) -> int:
    request = urllib.request.Request(url, method=method, headers={"Authorization": f"token {token}"})
    with urllib.request.urlopen(request, timeout=timeout) as response:
        return response.status


def find_chromium() -> Path | None:
    """The Chromium these tests drive: ``DYNOPT_LITE_CHROMIUM``, a ``chromium`` on the PATH, or
    Playwright's own (None when there is none)."""
    named = os.environ.get("DYNOPT_LITE_CHROMIUM")
    if named:
        return Path(named) if Path(named).exists() else None
    for command in ("chromium", "chromium-browser"):
        found = shutil.which(command)
        if found:
            return Path(found)
    try:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as playwright:
            bundled = Path(playwright.chromium.executable_path)
        return bundled if bundled.exists() else None
    except Exception:  # no Playwright, or no browser of its own
        return None


@pytest.fixture(scope="module")
def chromium() -> Path:
    """The browser's path; skips the test without one (fails under DYNOPT_LITE_REQUIRE_BROWSER=1)."""
    path = find_chromium()
    if path is None:
        message = f"no Chromium found for the real-browser tests: {BROWSER_HINT}"
        if os.environ.get("DYNOPT_LITE_REQUIRE_BROWSER") == "1":
            pytest.fail(message)
        pytest.skip(message)
    return path


@pytest.fixture
def lab(chromium, tmp_path):
    """A JupyterLab server on 127.0.0.1 serving copies of lessons 09 and 07; stopped with its kernels after."""
    work, settings, runtime = tmp_path / "lessons", tmp_path / "lab-settings", tmp_path / "runtime"
    for folder in (work, settings, runtime, tmp_path / "workspaces", tmp_path / "config"):
        folder.mkdir()
    for name, values in LAB_SETTINGS.items():
        (settings / name).parent.mkdir(parents=True, exist_ok=True)
        (settings / name).write_text(json.dumps(values))
    notebook = lesson_copy(work)
    method_notebook = lesson_copy(work, METHOD_LESSON, "stability_panel(")
    port, token = _free_port(), secrets.token_hex(16)
    env = {key: value for key, value in os.environ.items() if key != "MPLBACKEND"}
    env.update(
        {
            "DYNOPT_LITE_FAST": "1",
            "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]),
            "JUPYTERLAB_SETTINGS_DIR": str(settings),
            "JUPYTERLAB_WORKSPACES_DIR": str(tmp_path / "workspaces"),
            "JUPYTER_RUNTIME_DIR": str(runtime),
            "JUPYTER_CONFIG_DIR": str(tmp_path / "config"),
        }
    )
    command = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--no-browser",
        "--allow-root",
        "--ip=127.0.0.1",
        f"--port={port}",
        "--ServerApp.port_retries=0",
        f"--IdentityProvider.token={token}",
        f"--ServerApp.root_dir={work}",
        "--LabApp.news_url=",
        "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
    ]
    log_path = tmp_path / "jupyterlab.log"
    log = log_path.open("w")
    before = _children_of(os.getpid())
    server = subprocess.Popen(
        command,
        cwd=work,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"

    def stop():
        try:
            _request(f"{base}/api/shutdown", "POST", token)  # shuts its kernels down, then itself
            server.wait(timeout=20)
        except (OSError, urllib.error.URLError, subprocess.TimeoutExpired):
            pass
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if server.poll() is None:
                try:
                    os.killpg(server.pid, sig)
                    server.wait(timeout=10)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    pass
        # kernels run in sessions of their own: find them by the runtime folder in their command line
        leftovers = _processes_mentioning(f"{tmp_path}{os.sep}")
        for pid in leftovers:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        log.close()
        deadline = time.monotonic() + 15
        while _processes_mentioning(f"{tmp_path}{os.sep}") and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _processes_mentioning(f"{tmp_path}{os.sep}"), "processes of the JupyterLab server are left running"
        assert not leftovers, f"the server's shutdown left processes {leftovers} (killed)"
        while _children_of(os.getpid()) - before and time.monotonic() < deadline:
            time.sleep(0.2)  # Playwright's driver may take a moment to exit after the browser closed
        assert not (_children_of(os.getpid()) - before), "the test left child processes running"

    try:
        deadline = time.monotonic() + SERVER_START_TIMEOUT
        while True:
            assert server.poll() is None, f"JupyterLab exited early:\n{log_path.read_text()[-3000:]}"
            try:
                if _request(f"{base}/api/status", token=token) == 200:
                    break
            except (OSError, urllib.error.URLError):
                pass
            assert time.monotonic() < deadline, f"JupyterLab did not start:\n{log_path.read_text()[-3000:]}"
            time.sleep(0.25)
        yield {
            "base": base,
            "token": token,
            "notebook": notebook.name,
            "method_notebook": method_notebook.name,
            "log": log_path,
            "chromium": chromium,
        }
    finally:
        stop()


def _kernel_ready(lab) -> bool:
    """True when the server has a kernel that is idle with the page connected to it."""
    request = urllib.request.Request(f"{lab['base']}/api/kernels", headers={"Authorization": f"token {lab['token']}"})
    with urllib.request.urlopen(request, timeout=5) as response:
        kernels = json.load(response)
    return any(k.get("execution_state") == "idle" and k.get("connections", 0) >= 1 for k in kernels)


def _prompts(page) -> list[str]:
    return [p.strip() for p in page.locator(".jp-CodeCell .jp-InputPrompt").all_inner_texts()]


def _all_executed(page) -> bool:
    """Every code cell shows an execution count (none waiting or running)."""
    prompts = _prompts(page)
    return bool(prompts) and all(re.fullmatch(r"\[\d+\]:", p) for p in prompts)


def run_all_until(page, lab, done, timeout: float = RUN_ALL_TIMEOUT) -> int:
    """Run > Run All Cells once the kernel is ready, until ``done()``; again if the cells stopped
    unexecuted (a click that came while the page was still connecting to the kernel is lost)."""
    deadline = time.monotonic() + timeout
    clicked, attempts = None, 0
    while not done():
        now = time.monotonic()
        if now > deadline:
            raise AssertionError(
                f"the panel did not appear within {timeout} s of Run All ({attempts} "
                f"clicks); prompts {_prompts(page)}; outputs:\n{_outputs_text(page)[-4000:]}\n"
                f"server log:\n{lab['log'].read_text()[-3000:]}"
            )
        stalled = clicked is None or (
            now - clicked > 15 and any(p in ("[ ]:", "") for p in _prompts(page)) and "[*]:" not in _prompts(page)
        )
        if stalled and attempts < 3 and _kernel_ready(lab):
            page.locator("li.lm-MenuBar-item").filter(has_text=re.compile(r"^\s*Run\s*$")).click()
            page.locator('li.lm-Menu-item[data-command="runmenu:run-all"]').click()
            clicked, attempts = time.monotonic(), attempts + 1
        page.wait_for_timeout(500)
    return attempts


def _wait_for_change(page, locator, old_text: str, timeout: float) -> str:
    """The locator's text once it differs from ``old_text`` (fails after ``timeout`` s)."""
    deadline = time.monotonic() + timeout
    while (text := locator.inner_text()) == old_text:
        assert time.monotonic() < deadline, f"the panel still shows {old_text!r} after {timeout} s"
        page.wait_for_timeout(250)
    return text


def _outputs_text(page) -> str:
    return "\n".join(page.locator(".jp-OutputArea-output").all_inner_texts())


@contextlib.contextmanager
def _notebook_page(lab, notebook: str):
    """A headless Chromium page on ``notebook`` in the running JupyterLab; on leaving, the browser is
    closed and no Chromium process of this test may outlive it (stragglers are killed, then fail)."""
    from playwright.sync_api import sync_playwright  # a missing Playwright fails here

    marker = f"--dynopt-browser-test={secrets.token_hex(8)}"  # Chromium ignores it; it marks our processes
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=str(lab["chromium"]), headless=True, args=["--no-sandbox", "--disable-gpu", marker]
        )
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.set_default_timeout(60_000)
            page.goto(f"{lab['base']}/lab/tree/{notebook}?token={lab['token']}")
            page.locator(".jp-Notebook").first.wait_for()
            yield page
        finally:
            browser.close()
    leftovers = _processes_mentioning(marker)
    for pid in leftovers:
        os.kill(pid, signal.SIGKILL)
    assert not leftovers, f"Chromium processes {leftovers} outlived browser.close() (killed)"


def _run_panel(page, lab, slider_label: str, status_text: str):
    """Run All until the cell with the slider labelled ``slider_label`` shows a status containing
    ``status_text`` and every cell has run; no cell may have raised. Returns (slider, status, clicks)."""
    panel_cell = (
        page.locator(".jp-CodeCell").filter(has=page.locator(".widget-slider").filter(has_text=slider_label)).first
    )
    slider = panel_cell.locator(".widget-slider").filter(has_text=slider_label)
    status = panel_cell.locator(".widget-html").filter(has_text=status_text)
    clicks = run_all_until(page, lab, lambda: slider.count() > 0 and status.count() > 0 and _all_executed(page))
    outputs = _outputs_text(page)
    assert "Traceback (most recent call last)" not in outputs, outputs[-4000:]
    return slider, status, clicks


def test_suspension_lesson_slider_resolves_in_a_real_browser(lab, tmp_path):
    from playwright.sync_api import expect

    with _notebook_page(lab, lab["notebook"]) as page:
        slider, status, clicks = _run_panel(page, lab, "bump h", "peak seat acceleration")
        print(f"Run All clicked {clicks} time(s)")

        before = status.inner_text()
        readout = slider.locator(".widget-readout")
        value_before = readout.inner_text()
        match = PEAK.search(before)
        assert match and "Solve_Succeeded" in before, before

        handle = slider.locator(".noUi-handle")
        handle.focus()
        # one step down, h 0.050 -> 0.045 m, as the lesson invites ("lower the bump"): on the panel's
        # 121 points, which resolve the wheel hop, a higher bump (0.055 m) leaves the limits infeasible
        page.keyboard.press("ArrowLeft")
        expect(readout).not_to_have_text(value_before, timeout=10_000)
        after = _wait_for_change(page, status, before, RESOLVE_TIMEOUT)
        assert float(readout.inner_text()) < float(value_before)
        new_match = PEAK.search(after)
        assert new_match and "Solve_Succeeded" in after, after
        assert float(new_match.group(1)) != float(match.group(1)), (before, after)


def test_method_lesson_slider_recomputes_in_a_real_browser(lab):
    from playwright.sync_api import expect

    with _notebook_page(lab, lab["method_notebook"]) as page:
        slider, status, _ = _run_panel(page, lab, "ω h", "ω h =")

        before = status.inner_text()
        assert "ω h = 1.00" in before and "every formulation is stable" in before, before
        readout = slider.locator(".widget-readout")
        handle = slider.locator(".noUi-handle")
        handle.focus()
        page.keyboard.press("ArrowRight")  # one step: omega h 1.00 -> 1.05
        expect(readout).to_have_text("1.05", timeout=10_000)
        after = _wait_for_change(page, status, before, RESOLVE_TIMEOUT)
        assert "ω h = 1.05" in after and "every formulation is stable" in after, after

        readout.click()  # type a value into the readout, as a user may
        page.keyboard.press("Control+A")
        page.keyboard.type("2.1")
        page.keyboard.press("Enter")
        expect(readout).to_have_text("2.10", timeout=10_000)
        beyond = _wait_for_change(page, status, after, RESOLVE_TIMEOUT)
        assert "ω h = 2.10" in beyond and "unstable: cd" in beyond, beyond
