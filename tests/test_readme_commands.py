"""The README's command table and the ``gat-sim`` parsers name the same options."""

import re
from pathlib import Path

import pytest

from experiments.cli import COMMANDS, build_parser

README = Path(__file__).resolve().parents[1] / "README.md"
#: Options every command has, documented once under the table rather than in each row.
COMMON = {"--help", "--verbose"}


def _table_rows() -> dict[str, str]:
    text = README.read_text(encoding="utf-8")
    section = text.split("## Commands", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        m = re.match(r"\|\s*`gat-sim (\w+)", line)
        if m:
            rows[m.group(1)] = line
    return rows


def _parser_options(command: str) -> set[str]:
    sub = build_parser([command])._subparsers._group_actions[0].choices[command]  # type: ignore[union-attr]
    return {o for a in sub._actions for o in a.option_strings if o.startswith("--")} - COMMON


def test_the_readme_has_one_row_per_command():
    assert sorted(_table_rows()) == sorted(COMMANDS)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_the_readme_row_and_the_parser_name_the_same_options(command):
    documented = set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", _table_rows()[command]))
    assert documented == _parser_options(command), (
        f"README lacks {sorted(_parser_options(command) - documented)}, "
        f"parser lacks {sorted(documented - _parser_options(command))}"
    )
