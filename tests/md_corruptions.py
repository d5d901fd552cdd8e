"""Malformed machine-data files for the loader tests (Python reader and C loader alike).

`corruptions` takes the text of a good file written by build_scripts/gen_machine_data.py and
returns variants with one fault each, and the line where a loader must report it.
"""
from __future__ import annotations

import re


def _line_index(lines: list[str], pattern: str) -> int:
    """0-based index of the first line matching a regular expression."""
    for k, line in enumerate(lines):
        if re.match(pattern, line):
            return k
    raise ValueError(f"no line matches {pattern!r}")


def corruptions(text: str) -> list[tuple[str, str, int]]:
    """Corrupted variants of a good machine-data file written by gen_machine_data.py.

    Every variant carries one fault; the loader must report it at the returned 1-based line.
    Where the fault is something missing, the line is the one where the loader finds out:
    `end` for a missing table, the file's last line for a missing `end`.

    Returns:
        [(label, corrupted text, expected line)]
    """
    lines = text.splitlines()

    def joined(new_lines: list[str]) -> str:
        return "\n".join(new_lines) + "\n"

    variants = []
    header = _line_index(lines, r"srm-machine-data ")
    bad = list(lines)
    bad[header] = "srm-machine-data 2"
    variants.append(("wrong first line", joined(bad), header + 1))

    start = _line_index(lines, r"table Wf_xpsi ")
    rows = int(lines[start].split()[3])
    bad = lines[:start] + lines[start + 1 + rows:]
    variants.append(("missing table", joined(bad), _line_index(bad, r"end\s*$") + 1))

    row = _line_index(lines, r"table psi_xi ") + 3
    bad = list(lines)
    bad[row] = " ".join(lines[row].split()[:-1])
    variants.append(("row with too few numbers", joined(bad), row + 1))

    row = _line_index(lines, r"table T_xpsi ") + 5
    bad = list(lines)
    values = lines[row].split()
    values[len(values) // 2] = "nan"
    bad[row] = " ".join(values)
    variants.append(("NaN value", joined(bad), row + 1))

    axis = _line_index(lines, r"axis i ") + 1
    bad = list(lines)
    values = lines[axis].split()
    values[2], values[3] = values[3], values[2]
    bad[axis] = " ".join(values)
    variants.append(("non-monotone axis", joined(bad), axis + 1))

    row = _line_index(lines, r"table psi_xi ") + 10
    bad = list(lines)
    values = lines[row].split()
    values[6] = values[4]           # psi drops back below its predecessor
    bad[row] = " ".join(values)
    variants.append(("psi not increasing in i", joined(bad), row + 1))

    end = _line_index(lines, r"end\s*$")
    bad = lines[:end] + lines[end + 1:]
    variants.append(("missing end", joined(bad), len(bad)))

    table = _line_index(lines, r"table T_xi ")
    bad = list(lines)
    bad[table] = bad[table].replace(" N.m ", " Nm ")
    variants.append(("wrong unit", joined(bad), table + 1))

    table = _line_index(lines, r"table i_xT ")
    bad = list(lines)
    name, unit, n_rows, n_cols = lines[table].split()[1:]
    bad[table] = f"table {name} {unit} {n_rows} {int(n_cols) - 1}"
    variants.append(("table size not matching its axes", joined(bad), table + 1))
    return variants
