"""Repository conventions: the README's commands, CI script, and notebooks stored clean."""
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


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


def test_ci_runs_the_readme_test_command_in_a_fresh_venv():
    script = (ROOT / ".ci" / "run").read_text()
    assert quickstart_commands()[1] in script.splitlines()
    assert "python3 -m venv" in script
    assert "exit 1" in script.split("-eq 5", 1)[1].split("fi", 1)[0]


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
