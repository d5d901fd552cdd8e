"""Malformed machine-data files for the tests of the C loader (fmu_src/machine/machine_data.c),
the project's one machine-data validator.

`corruption_cases` takes the text of a good file written by build_scripts/gen_machine_data.py and
returns variants with one fault each, the line where the loader must report it and the message
it must give there; `corruptions` is the same without the message. One case per rule of the
loader (docs/machine-data-format.md, "What the loader checks").
"""

from __future__ import annotations

import re
from typing import NamedTuple


class Corruption(NamedTuple):
    label: str
    text: str  # the corrupted file
    line: int  # 1-based line the loader must name
    expected: str  # the loader's message after "<file>:<line>: "


def _line_index(lines: list[str], pattern: str) -> int:
    """0-based index of the first line matching a regular expression."""
    for k, line in enumerate(lines):
        if re.match(pattern, line):
            return k
    raise ValueError(f"no line matches {pattern!r}")


def _g(text: str) -> str:
    """A number as the loader prints it (C's %g)."""
    return "%g" % float(text)


def _joined(lines: list[str]) -> str:
    return "\n".join(lines) + "\n"


def _replaced(lines: list[str], index: int, new: str) -> list[str]:
    bad = list(lines)
    bad[index] = new
    return bad


def _inserted(lines: list[str], index: int, new: list[str]) -> list[str]:
    return lines[:index] + new + lines[index:]


def _block(lines: list[str], header: int) -> int:
    """Index one past an axis or table record and its value lines."""
    fields = lines[header].split()
    return header + 1 + (1 if fields[0] == "axis" else int(fields[3]))


def corruption_cases(text: str) -> list[Corruption]:
    """Corrupted variants of a good machine-data file written by gen_machine_data.py.

    Every variant carries one fault; the loader must report it at the returned 1-based line.
    Where the fault is something missing, the line is the one where the loader finds out:
    `end` for a missing record, axis or table, the file's last line for a missing `end`.
    The first nine are the historical cases (tests elsewhere pick them by position).
    """
    lines = text.splitlines()
    cases: list[Corruption] = []

    def add(label: str, bad: list[str], line: int, expected: str) -> None:
        cases.append(Corruption(label, _joined(bad), line, expected))

    def end_of(bad: list[str]) -> int:
        return _line_index(bad, r"end\s*$") + 1

    header = _line_index(lines, r"srm-machine-data ")
    add(
        "wrong first line",
        _replaced(lines, header, "srm-machine-data 2"),
        header + 1,
        "the first record must be 'srm-machine-data 1', found 'srm-machine-data 2'",
    )

    start = _line_index(lines, r"table Wf_xpsi ")
    bad = lines[:start] + lines[_block(lines, start) :]
    add("missing table", bad, end_of(bad), "table 'Wf_xpsi' is missing (expected before 'end')")

    row = _line_index(lines, r"table psi_xi ") + 3
    values = lines[row].split()
    add(
        "row with too few numbers",
        _replaced(lines, row, " ".join(values[:-1])),
        row + 1,
        f"table 'psi_xi' row 3: expected {len(values)} numbers, found {len(values) - 1}",
    )

    row = _line_index(lines, r"table T_xpsi ") + 5
    values = lines[row].split()
    values[len(values) // 2] = "nan"
    add(
        "NaN value",
        _replaced(lines, row, " ".join(values)),
        row + 1,
        f"table 'T_xpsi' row 5: value {len(values) // 2 + 1} must be finite, found 'nan'",
    )

    axis = _line_index(lines, r"axis i ") + 1
    values = lines[axis].split()
    values[2], values[3] = values[3], values[2]
    add(
        "non-monotone axis",
        _replaced(lines, axis, " ".join(values)),
        axis + 1,
        f"axis 'i' must be strictly increasing (value 4: {_g(values[3])} after {_g(values[2])})",
    )

    row = _line_index(lines, r"table psi_xi ") + 10
    values = lines[row].split()
    values[6] = values[4]  # psi drops back below its predecessor
    add(
        "psi not increasing in i",
        _replaced(lines, row, " ".join(values)),
        row + 1,
        f"table 'psi_xi' row 10: must be strictly increasing along 'i' "
        f"(value 7: {_g(values[6])} after {_g(values[5])})",
    )

    end = _line_index(lines, r"end\s*$")
    bad = lines[:end] + lines[end + 1 :]
    add("missing end", bad, len(bad), "the file must close with 'end' (truncated?)")

    table = _line_index(lines, r"table T_xi ")
    add(
        "wrong unit",
        _replaced(lines, table, lines[table].replace(" N.m ", " Nm ")),
        table + 1,
        "table 'T_xi' must be in N.m, not Nm",
    )

    table = _line_index(lines, r"table i_xT ")
    name, unit, n_rows, n_cols = lines[table].split()[1:]
    add(
        "table size not matching its axes",
        _replaced(lines, table, f"table {name} {unit} {n_rows} {int(n_cols) - 1}"),
        table + 1,
        f"table 'i_xT' must be {n_rows} x {n_cols} (axes 'x' x 'T'), header says {n_rows} x {int(n_cols) - 1}",
    )

    # ---- the header records
    add(
        "comments only",
        ["# a machine-data file with nothing in it"],
        1,
        "the file is empty: the first record must be 'srm-machine-data 1'",
    )

    name = _line_index(lines, r"name ")
    rotor = _line_index(lines, r"rotor_poles ")
    add(
        "name twice",
        _inserted(lines, rotor + 1, ["name another machine"]),
        rotor + 2,
        f"'name' appears twice (first on line {name + 1})",
    )

    source = _line_index(lines, r"source ")
    add(
        "source twice",
        _inserted(lines, source + 1, ["source measured"]),
        source + 2,
        f"'source' appears twice (first on line {source + 1})",
    )

    add("name without the machine's name", _replaced(lines, name, "name"), name + 1, "'name' needs the machine's name")

    add(
        "source without text",
        _replaced(lines, source, "source   "),
        source + 1,
        "'source' needs a description of where the tables come from",
    )

    phases = _line_index(lines, r"phases ")
    add(
        "phases not a positive integer",
        _replaced(lines, phases, "phases 0"),
        phases + 1,
        "'phases' needs one positive integer, found '0'",
    )

    add(
        "rotor_poles not an integer",
        _replaced(lines, rotor, "rotor_poles 8.5"),
        rotor + 1,
        "'rotor_poles' needs one positive integer, found '8.5'",
    )

    add(
        "unknown record",
        _inserted(lines, rotor + 1, ["poles 20"]),
        rotor + 2,
        "unknown record 'poles' (expected name, phases, stator_poles, rotor_poles, source, axis, table or end)",
    )

    stator = _line_index(lines, r"stator_poles ")
    axis_x = _line_index(lines, r"axis x ")
    bad = _inserted(lines, axis_x + 2, [lines[stator]])
    del bad[stator]
    add("stator_poles after the axes", bad, axis_x + 2, "'stator_poles' must come before the axes")

    bad = lines[:rotor] + lines[rotor + 1 :]
    add("rotor_poles missing", bad, _line_index(bad, r"axis ") + 1, "'rotor_poles' must come before the axes")

    bad = lines[:phases] + lines[phases + 1 :]
    add("phases missing", bad, end_of(bad), "the 'phases' record is missing (expected before the axes)")

    bad = lines[:name] + lines[name + 1 :]
    add("name missing", bad, end_of(bad), "the 'name' record is missing (expected before the axes)")

    # ---- axes
    axis_i = _line_index(lines, r"axis i ")
    add(
        "axis record without its length",
        _replaced(lines, axis_i, "axis i A"),
        axis_i + 1,
        "expected 'axis <name> <unit> <n>', found 'axis i A'",
    )

    axis_t = _line_index(lines, r"axis T ")
    add(
        "unknown axis",
        _replaced(lines, axis_t, lines[axis_t].replace("axis T ", "axis torque ")),
        axis_t + 1,
        "unknown axis 'torque' (expected x, i, psi or T)",
    )

    axis_psi = _line_index(lines, r"axis psi ")
    add(
        "axis in the wrong unit",
        _replaced(lines, axis_psi, lines[axis_psi].replace(" Wb ", " Vs ")),
        axis_psi + 1,
        "axis 'psi' must be in Wb, not Vs",
    )

    block = lines[axis_psi : axis_psi + 2]
    add(
        "axis twice",
        _inserted(lines, axis_psi + 2, block),
        axis_psi + 3,
        f"axis 'psi' appears twice (first on line {axis_psi + 1})",
    )

    bad = _replaced(lines, axis_t, "axis T N.m 1")
    add("axis with one point", _replaced(bad, axis_t + 1, "0"), axis_t + 1, "axis 'T' needs at least 2 points, got 1")

    values = lines[axis_i + 1].split()
    values[0] = "-0.5"
    add(
        "axis not starting at 0",
        _replaced(lines, axis_i + 1, " ".join(values)),
        axis_i + 2,
        "axis 'i' must start at 0, starts at -0.5",
    )

    values = lines[axis_x + 1].split()
    half_pitch = values[-1]
    values[-1] = _g(str(0.5 * (float(values[-1]) + float(values[-2]))))
    add(
        "x not ending at the aligned position",
        _replaced(lines, axis_x + 1, " ".join(values)),
        axis_x + 2,
        f"axis 'x' must end at the aligned position S = 180/rotor_poles = {_g(half_pitch)} deg, ends at {values[-1]}",
    )

    values = lines[axis_psi + 1].split()
    values[1] = "0,02"
    add(
        "axis value not a number",
        _replaced(lines, axis_psi + 1, " ".join(values)),
        axis_psi + 2,
        "axis 'psi': value 2 must be a number, found '0,02'",
    )

    # ---- tables
    row = _line_index(lines, r"table Wc_xi ") + 2
    values = lines[row].split()
    add(
        "row with too many numbers",
        _replaced(lines, row, " ".join(values + ["1"])),
        row + 1,
        f"table 'Wc_xi' row 2: expected {len(values)} numbers, found {len(values) + 1}",
    )

    row = _line_index(lines, r"table i_xpsi ") + 4
    values = lines[row].split()
    values[-1] = "1e999"  # overflows to inf
    add(
        "value out of range",
        _replaced(lines, row, " ".join(values)),
        row + 1,
        f"table 'i_xpsi' row 4: value {len(values)} must be finite, found '1e999'",
    )

    row = _line_index(lines, r"table i_xpsi ") + 7
    values = lines[row].split()
    values[3] = values[2]
    add(
        "i not increasing in psi",
        _replaced(lines, row, " ".join(values)),
        row + 1,
        f"table 'i_xpsi' row 7: must be strictly increasing along 'psi' "
        f"(value 4: {_g(values[3])} after {_g(values[2])})",
    )

    table = _line_index(lines, r"table psi_xT ")
    bad = lines[: table + 3]
    n_cols = lines[table].split()[4]
    add(
        "file cut inside a table",
        bad,
        len(bad),
        f"end of file while reading table 'psi_xT' row 3: expected {n_cols} numbers",
    )

    table = _line_index(lines, r"table psi_xi ")
    add(
        "table record without its size",
        _replaced(lines, table, "table psi_xi Wb 46"),
        table + 1,
        "expected 'table <name> <unit> <rows> <cols>', found 'table psi_xi Wb 46'",
    )

    table = _line_index(lines, r"table Wc_xi ")
    add(
        "unknown table",
        _replaced(lines, table, lines[table].replace("Wc_xi", "W_xi")),
        table + 1,
        "unknown table 'W_xi' (expected psi_xi, T_xi, Wc_xi, i_xpsi, T_xpsi, Wf_xpsi, psi_xT or i_xT)",
    )

    table = _line_index(lines, r"table T_xi ")
    block = lines[table : _block(lines, table)]
    after = _block(lines, table)
    add(
        "table twice",
        _inserted(lines, after, block),
        after + 1,
        f"table 'T_xi' appears twice (first on line {table + 1})",
    )

    bad = lines[:axis_t] + lines[axis_t + 2 :]
    bad = _inserted(bad, _line_index(bad, r"end\s*$"), lines[axis_t : axis_t + 2])
    add(
        "table before its axes",
        bad,
        _line_index(bad, r"table psi_xT ") + 1,
        "table 'psi_xT' must come after its axes 'x' and 'T'",
    )

    bad = [line for k, line in enumerate(lines) if not axis_t <= k < axis_t + 2]
    for name in ("psi_xT", "i_xT"):
        start = _line_index(bad, rf"table {name} ")
        bad = bad[:start] + bad[_block(bad, start) :]
    add("axis missing", bad, end_of(bad), "axis 'T' is missing (expected before 'end')")

    # ---- the end
    add(
        "text after end",
        lines[: end + 1] + ["# a comment is fine", "phases 3"],
        end + 3,
        f"nothing but comments may follow 'end' (line {end + 1}), found 'phases 3'",
    )

    add(
        "end not alone on its line",
        _replaced(lines, end, "end of tables"),
        end + 1,
        "'end' must stand alone on its line, found 'of tables' after it",
    )
    return cases


def corruptions(text: str) -> list[tuple[str, str, int]]:
    """(label, corrupted text, expected line) of every case of `corruption_cases`."""
    return [(case.label, case.text, case.line) for case in corruption_cases(text)]
