"""The README's Quick start is what CI runs."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def quick_start_commands():
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```\n(.+?)\n```", section)


def test_quick_start_has_two_commands_and_ci_runs_the_test_one():
    cmds = quick_start_commands()
    assert len(cmds) == 2
    assert "pytest" in cmds[1] and "[test]" in cmds[1]
    ci_lines = (ROOT / ".ci" / "run").read_text().splitlines()
    assert cmds[1] in ci_lines


def test_every_command_is_documented():
    from mbs.cli import build_parser
    text = (ROOT / "README.md").read_text()
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in sub.choices:
        assert f"### `taxisim {name}" in text, name
