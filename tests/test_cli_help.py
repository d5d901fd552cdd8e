"""Every subcommand says what it does and what each argument is, with one default (issue 22,
item 11), and `info`'s table stays aligned for any FMU."""

from __future__ import annotations

import argparse
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from srm_cosim.cli import main
from srm_cosim.cli.app import COMMANDS, build_parser
from srm_cosim.cli.info import HEADER, variable_table
from srm_cosim.locations import fmu_path


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser([name])
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_subcommand_and_argument_has_help_and_one_default(name):
    parser = _subparser(name)
    assert parser.description, f"{name} has no description"
    formatter = parser._get_formatter()
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        label = "/".join(action.option_strings) or action.dest
        assert action.help, f"{name} {label}: no help"
        text = formatter._get_help_string(action) % {"default": action.default}
        assert text.count("(default") <= 1, f"{name} {label}: {text}"
        for empty in ("(default: None)", "(default: [])", "(default: False)"):
            assert empty not in text, f"{name} {label}: {text}"
    assert "(default: None)" not in parser.format_help()


cell = st.text(alphabet=st.characters(min_codepoint=33, max_codepoint=126), min_size=1, max_size=12)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(cell, cell, cell, cell, cell, st.text(max_size=20)), max_size=6))
def test_the_variable_table_keeps_every_column_under_its_header(rows):
    lines = variable_table(rows)
    starts = [m.start() for m in re.finditer(r"\S+", lines[0])][: len(HEADER) - 1]
    for line in lines[1:]:
        assert [m.start() for m in re.finditer(r"\S+", line)][: len(starts)] == starts, lines


def test_info_prints_its_table_under_a_full_header(capsys):
    assert main(["info", str(fmu_path("SRMPlant"))]) == 0
    out = capsys.readouterr().out.splitlines()
    header = next(line for line in out if line.strip().startswith("causality"))
    assert header.split() == list(HEADER)
