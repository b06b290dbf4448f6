"""The README's commands are the ones CI runs and the ones that exist."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _code_lines(text):
    lines, inside = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            inside = not inside
        elif inside:
            lines.append(line.strip())
    return lines


def test_ci_runs_exactly_the_readme_test_command():
    readme = _code_lines((ROOT / "README.md").read_text())
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()
          if line.strip() and not line.lstrip().startswith(("#", "set ", "cd ", "rm "))]
    assert readme[1] in ci, "the README's second command must be the test command CI runs"
    assert "pytest" in readme[1] and "pip install" in readme[1]


def test_readme_main_command_installs_and_runs_conedea():
    first = _code_lines((ROOT / "README.md").read_text())[0]
    assert first.startswith("python3 -m venv .venv && .venv/bin/pip install")
    assert ".venv/bin/conedea" in first
