"""The pages in docs/ against what they describe: every link leads to a file, the statuses
table lists the statuses the supervisor knows, and the command-line page names every option
each command accepts (read from the command's own --help)."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ivs_drake.servo.supervisor import RUN_STATUSES

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
COMMANDS = ("run", "preview", "plot", "compare", "campaign", "scenarios")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_link_and_named_page_exists(page):
    text = page.read_text()
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    named = re.findall(r"(?<![\w/.])(docs/[\w/.-]+\.(?:md|png|yaml)|CHANGELOG\.md)", text)
    for target in links:
        if "://" not in target:
            assert (page.parent / target).exists(), f"{page.name}: link {target}"
    for target in named:
        assert (ROOT / target).exists(), f"{page.name}: {target}"


def test_the_statuses_table_lists_every_status_once():
    text = (ROOT / "docs" / "statuses.md").read_text()
    rows = re.findall(r"^\| `([a-z_]+)` \|", text, flags=re.MULTILINE)
    assert rows == list(RUN_STATUSES)


def _options_of(command: str) -> set[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    out = subprocess.run([sys.executable, "-m", "ivs_drake", command, "--help"],
                         capture_output=True, text=True, env=env, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    return set(re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", out.stdout)) - {"--help"}


def _synopsis() -> dict[str, str]:
    """command -> its lines of the synopsis at the top of docs/cli.md."""
    text = (ROOT / "docs" / "cli.md").read_text()
    block = re.search(r"\n((?:    .*\n)+)", text).group(1)
    parts = re.split(r"^    ivs-drake (\w+)", block, flags=re.MULTILINE)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts), 2)}


def test_the_synopsis_has_every_command():
    assert set(_synopsis()) == set(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_the_synopsis_names_every_option(command):
    options = _options_of(command)
    if command != "scenarios":
        assert options  # the help was read
    missing = {option for option in options
               if not re.search(re.escape(option) + r"(?![\w-])", _synopsis()[command])}
    aliases = {"--figure-format"}  # documented beside --format
    assert missing <= aliases, f"docs/cli.md's synopsis of {command} lacks {sorted(missing)}"
    for alias in options & aliases:
        assert f"`{alias}`" in (ROOT / "docs" / "cli.md").read_text()
