"""The README: its test command is the one CI runs, its quick test loop runs, its picture is
there, and it stays a front door (the details live in docs/)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def test_ci_runs_the_readme_test_command():
    readme = README.splitlines()
    marker = readme.index("<!-- test-command -->")
    assert readme[marker + 1] == "```bash"
    command = readme[marker + 2]
    assert "pytest" in command and "pip install" in command
    ci_lines = (ROOT / ".ci" / "run").read_text().splitlines()
    assert command in ci_lines


def _quick_loop_commands() -> list[list[str]]:
    """The README's `python -m pytest -m "not slow" ...` lines, as argument lists."""
    commands = []
    for line in README.splitlines():
        if line.startswith("python -m pytest ") and "not slow" in line:
            command = line.split("#", 1)[0].strip()
            commands.append(re.findall(r'"[^"]*"|\S+', command))
    return [[arg.strip('"') for arg in command] for command in commands]


def test_the_quick_loop_is_documented():
    commands = _quick_loop_commands()
    assert len(commands) >= 2
    assert all(command[:5] == ["python", "-m", "pytest", "-m", "not slow"] for command in commands)


@pytest.mark.parametrize("k", range(2))
def test_the_quick_loop_commands_collect_their_tests(k):
    """Each quick-loop line is accepted by pytest with this pyproject's addopts (an option
    that clashes with them, e.g. disabling the plugin they name, exits 4) and collects
    tests, the slow ones deselected."""
    command = _quick_loop_commands()[k]
    out = subprocess.run([sys.executable, *command[1:], "--collect-only", "-q"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    summary = out.stdout.strip().splitlines()[-1]
    assert re.match(r"\d+(/\d+)? tests collected", summary), summary


def test_the_readme_shows_its_picture_and_it_is_small():
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README)
    assert images == ["docs/images/fig7_panels.png"]
    picture = ROOT / images[0]
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert picture.stat().st_size < 300_000


def test_the_readme_is_a_front_door():
    assert len(README.splitlines()) <= 200
    for page in ("cli", "scenarios", "statuses", "architecture", "results", "benchmarks",
                 "method", "robustness", "targets", "timeseries", "workcell", "extending"):
        assert f"(docs/{page}.md)" in README, page
