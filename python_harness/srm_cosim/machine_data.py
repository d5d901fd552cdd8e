"""Reader, writer and bilinear lookups for srm-machine-data v1 files (docs/machine-data-format.md).

This module is the Python side's single source of the file format: the generator in
build_scripts/ writes through `write`, the harness and the tests read through `load`. The
lookups mirror the C loader (fmu_src/machine/machine_data.h): x is clamped to [0, S], the edge
cell is extended linearly outside the second axis, positions are folded with a torque sign.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import numpy as np

FORMAT_HEADER = "srm-machine-data 1"

#: axis name -> unit as written in the file (x is stored in degrees, held in rad in memory)
AXIS_UNITS: dict[str, str] = {"x": "deg", "i": "A", "psi": "Wb", "T": "N.m"}

#: table name -> (unit, name of its second axis); the first axis is always x
TABLES: dict[str, tuple[str, str]] = {
    "psi_xi": ("Wb", "i"),
    "T_xi": ("N.m", "i"),
    "Wc_xi": ("J", "i"),
    "i_xpsi": ("A", "psi"),
    "T_xpsi": ("N.m", "psi"),
    "Wf_xpsi": ("J", "psi"),
    "psi_xT": ("Wb", "T"),
    "i_xT": ("A", "T"),
}

#: tables that must be strictly increasing along their second axis
INCREASING_TABLES = ("psi_xi", "i_xpsi")

#: attribute name of each axis in MachineData ("T" is a poor attribute name next to T_xi)
AXIS_ATTRIBUTES: dict[str, str] = {"x": "x", "i": "i", "psi": "psi", "T": "torque"}

# x must end at S = 180/Nr deg to this relative tolerance (the C loader's uniformity tolerance)
_END_TOLERANCE = 1e-9

# A C strtod decimal; hexadecimal floats and Python's digit separators are not part of the format.
_DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z")
_NON_FINITE = re.compile(r"[+-]?(nan(\([0-9a-zA-Z_]*\))?|inf|infinity)\Z", re.IGNORECASE)
_INTEGER = re.compile(r"[+-]?\d+\Z")


class MachineDataError(ValueError):
    """A fault in a machine-data file; the message reads "<file>:<line>: <what was expected>"."""

    def __init__(self, path: str | Path, line: int, expected: str) -> None:
        super().__init__(f"{path}:{line}: {expected}")
        self.path = str(path)
        self.line = line
        self.expected = expected


@dataclass(frozen=True, eq=False)
class MachineData:
    """Machine tables over 0 <= x <= S (x in rad; i in A, psi in Wb, torque in N.m, energies in J).

    Tables are 2-D arrays indexed [x index, second-axis index]; all arrays are read-only.
    """

    name: str
    phases: int
    stator_poles: int | None
    rotor_poles: int
    source: str | None
    x: np.ndarray
    i: np.ndarray
    psi: np.ndarray
    torque: np.ndarray
    psi_xi: np.ndarray
    T_xi: np.ndarray
    Wc_xi: np.ndarray
    i_xpsi: np.ndarray
    T_xpsi: np.ndarray
    Wf_xpsi: np.ndarray
    psi_xT: np.ndarray
    i_xT: np.ndarray

    @property
    def half_pitch(self) -> float:
        """S = pi/Nr [rad], the aligned position."""
        return math.pi / self.rotor_poles

    @property
    def stroke(self) -> float:
        """Stroke angle 2*pi/(m*Nr) [rad] between successive phases."""
        return 2.0 * math.pi / (self.phases * self.rotor_poles)

    def axis(self, axis_name: str) -> np.ndarray:
        """The axis called `axis_name` in the file ("x", "i", "psi" or "T")."""
        return getattr(self, AXIS_ATTRIBUTES[axis_name])

    def table(self, table_name: str) -> np.ndarray:
        """The table called `table_name` (one of TABLES)."""
        if table_name not in TABLES:
            raise KeyError(f"unknown table {table_name!r}; expected one of {', '.join(TABLES)}")
        return getattr(self, table_name)

    def second_axis(self, table_name: str) -> np.ndarray:
        """The axis a table's columns run over."""
        return self.axis(TABLES[table_name][1])


def make_machine_data(*, name: str, phases: int, stator_poles: int | None, rotor_poles: int,
                      source: str | None, axes: Mapping[str, np.ndarray],
                      tables: Mapping[str, np.ndarray]) -> MachineData:
    """Builds a MachineData from axes (keys of AXIS_UNITS, x in rad) and tables (keys of TABLES).

    Shapes are checked; values are copied into read-only float arrays.
    """
    def frozen(values: np.ndarray) -> np.ndarray:
        array = np.array(values, dtype=float)
        array.setflags(write=False)
        return array

    axis_arrays = {AXIS_ATTRIBUTES[n]: frozen(axes[n]) for n in AXIS_UNITS}
    table_arrays = {n: frozen(tables[n]) for n in TABLES}
    for table_name, (_, second) in TABLES.items():
        expected = (len(axes["x"]), len(axes[second]))
        if table_arrays[table_name].shape != expected:
            raise ValueError(f"table {table_name} has shape {table_arrays[table_name].shape}, "
                             f"expected {expected}")
    return MachineData(name=name, phases=phases, stator_poles=stator_poles,
                       rotor_poles=rotor_poles, source=source, **axis_arrays, **table_arrays)


# ----------------------------------------------------------------------------------------------
# Writing


def _format_row(values: np.ndarray) -> str:
    return " ".join("%.12g" % v for v in values)


def _format_axis(values: np.ndarray, in_degrees: bool) -> str:
    """Shortest decimals (12 to 17 digits) that read back to exactly these values.

    Exact axes keep uniform steps uniform, so the C and Python lookups agree to round-off;
    x is written in degrees and must convert back to the same radians.
    """
    def shortest(value: float) -> str:
        written = math.degrees(value) if in_degrees else value
        for digits in range(12, 18):
            text = "%.*g" % (digits, written)
            read = float(np.radians(float(text))) if in_degrees else float(text)
            if read == value:
                break
        return text
    return " ".join(shortest(float(v)) for v in values)


def _check_free_text(label: str, text: str) -> None:
    if "#" in text or "\n" in text or "\r" in text or not text.strip():
        raise ValueError(f"{label} must be one non-empty line without '#': {text!r}")


def write(path: str | Path, md: MachineData, comments: Sequence[str] = ()) -> None:
    """Writes `md` as a srm-machine-data v1 file: axes exactly, table values as %.12g.

    Parameters:
        path: output file (its directory must exist)
        md: the machine; md.x in rad (written in degrees)
        comments: lines written as `# ...` comments after the first line
    """
    _check_free_text("name", md.name)
    if md.source is not None:
        _check_free_text("source", md.source)
    lines = [FORMAT_HEADER]
    lines += [f"# {c}".rstrip() for text in comments for c in text.splitlines()]
    lines.append(f"name {md.name.strip()}")
    lines.append(f"phases {md.phases}")
    if md.stator_poles is not None:
        lines.append(f"stator_poles {md.stator_poles}")
    lines.append(f"rotor_poles {md.rotor_poles}")
    if md.source is not None:
        lines.append(f"source {md.source.strip()}")
    for axis_name, unit in AXIS_UNITS.items():
        values = md.axis(axis_name)
        lines.append(f"axis {axis_name} {unit} {len(values)}")
        lines.append(_format_axis(values, in_degrees=axis_name == "x"))
    for table_name, (unit, _) in TABLES.items():
        data = md.table(table_name)
        lines.append(f"table {table_name} {unit} {data.shape[0]} {data.shape[1]}")
        lines.extend(_format_row(row) for row in data)
    lines.append("end")
    Path(path).write_text("\n".join(lines) + "\n", encoding="ascii")


# ----------------------------------------------------------------------------------------------
# Reading


class _Lines:
    """Content lines of a file (comments stripped, blank lines skipped) with their numbers."""

    def __init__(self, path: str | Path, text: str) -> None:
        self.path = path
        self._raw = text.splitlines()
        self._iter: Iterator[tuple[int, str]] = self._content()
        self.last_line = max(len(self._raw), 1)

    def _content(self) -> Iterator[tuple[int, str]]:
        for number, raw in enumerate(self._raw, start=1):
            content = raw.split("#", 1)[0].strip()
            if content:
                yield number, content

    def next(self, expected: str) -> tuple[int, str]:
        """The next content line; at end of file fails with `expected`."""
        try:
            return next(self._iter)
        except StopIteration:
            raise self.error(self.last_line, expected) from None

    def remaining(self) -> Iterator[tuple[int, str]]:
        return self._iter

    def error(self, line: int, expected: str) -> MachineDataError:
        return MachineDataError(self.path, line, expected)


def _parse_number(token: str) -> float | None:
    """A finite decimal, NaN/inf as nan, anything else as None."""
    if _DECIMAL.match(token):
        value = float(token)
        return value if math.isfinite(value) else math.nan  # overflow like 1e999
    if _NON_FINITE.match(token):
        return math.nan
    return None


def _parse_numbers(lines: _Lines, line: int, content: str, count: int, what: str) -> np.ndarray:
    tokens = content.split()
    if len(tokens) != count:
        raise lines.error(line, f"{count} numbers expected ({what}), found {len(tokens)}")
    values = np.empty(count)
    for k, token in enumerate(tokens):
        value = _parse_number(token)
        if value is None:
            raise lines.error(line, f"a number expected ({what}, value {k + 1}), found {token!r}")
        if math.isnan(value):
            raise lines.error(line, f"a finite number expected ({what}, value {k + 1}), "
                                    f"found {token!r}")
        values[k] = value
    return values


def _parse_positive_int(lines: _Lines, line: int, token: str, what: str) -> int:
    if not _INTEGER.match(token) or int(token) < 1:
        raise lines.error(line, f"a positive integer expected for {what}, found {token!r}")
    return int(token)


def _first_decrease(values: np.ndarray) -> int | None:
    """Index k of the first values[k] <= values[k-1], or None if strictly increasing."""
    bad = np.nonzero(np.diff(values) <= 0.0)[0]
    return int(bad[0]) + 1 if bad.size else None


class _Reader:
    """Parses records in file order and reports the first fault."""

    def __init__(self, path: str | Path, text: str) -> None:
        self.lines = _Lines(path, text)
        self.header: dict[str, tuple[int, str]] = {}      # record -> (line, text)
        self.axes: dict[str, tuple[int, np.ndarray]] = {}
        self.tables: dict[str, tuple[int, np.ndarray]] = {}
        self.table_shapes: dict[str, tuple[int, int, int]] = {}  # name -> (line, rows, cols)

    def read(self) -> MachineData:
        line, content = self.lines.next(f"'{FORMAT_HEADER}' expected")
        if content.split() != FORMAT_HEADER.split():
            expected = (f"version 1 expected ('{FORMAT_HEADER}')"
                        if content.split()[0] == "srm-machine-data"
                        else f"'{FORMAT_HEADER}' expected as the first line")
            raise self.lines.error(line, expected)
        while True:
            line, content = self.lines.next("'end' expected")
            keyword, _, rest = content.partition(" ")
            rest = rest.strip()
            if keyword == "end":
                if rest:
                    raise self.lines.error(line, "nothing expected after 'end' on its line")
                return self._finish(line)
            self._record(line, keyword, rest)

    def _record(self, line: int, keyword: str, rest: str) -> None:
        if keyword in ("name", "source", "phases", "stator_poles", "rotor_poles"):
            if keyword in self.header:
                raise self.lines.error(line, f"'{keyword}' expected only once "
                                             f"(first on line {self.header[keyword][0]})")
            if not rest:
                raise self.lines.error(line, f"a value expected after '{keyword}'")
            if keyword not in ("name", "source"):
                if len(rest.split()) != 1:
                    raise self.lines.error(line, f"one integer expected after '{keyword}'")
                _parse_positive_int(self.lines, line, rest, keyword)
            self.header[keyword] = (line, rest)
        elif keyword == "axis":
            self._axis(line, rest.split())
        elif keyword == "table":
            self._table(line, rest.split())
        else:
            raise self.lines.error(line, "a record expected (name, phases, stator_poles, "
                                         f"rotor_poles, source, axis, table, end), found {keyword!r}")

    def _axis(self, line: int, tokens: list[str]) -> None:
        if len(tokens) != 3:
            raise self.lines.error(line, "'axis <name> <unit> <n>' expected")
        axis_name, unit, count_token = tokens
        if axis_name not in AXIS_UNITS:
            raise self.lines.error(line, f"an axis name expected ({', '.join(AXIS_UNITS)}), "
                                         f"found {axis_name!r}")
        if axis_name in self.axes:
            raise self.lines.error(line, f"axis {axis_name} expected only once "
                                         f"(first on line {self.axes[axis_name][0]})")
        if unit != AXIS_UNITS[axis_name]:
            raise self.lines.error(line, f"unit {AXIS_UNITS[axis_name]} expected for axis "
                                         f"{axis_name}, found {unit!r}")
        count = _parse_positive_int(self.lines, line, count_token, f"the length of axis {axis_name}")
        if count < 2:
            raise self.lines.error(line, f"at least 2 values expected on axis {axis_name}")
        values_line, content = self.lines.next(f"a line of {count} numbers expected (axis {axis_name})")
        values = _parse_numbers(self.lines, values_line, content, count, f"axis {axis_name}")
        bad = _first_decrease(values)
        if bad is not None:
            raise self.lines.error(values_line, f"axis {axis_name} strictly increasing expected "
                                                f"(value {bad + 1} <= value {bad})")
        if values[0] != 0.0:
            raise self.lines.error(values_line, f"axis {axis_name} expected to start at 0")
        self.axes[axis_name] = (values_line, values)
        self._check_x_end()
        for table_name, (table_line, rows, cols) in self.table_shapes.items():
            self._check_table_shape(table_line, table_name, rows, cols)

    def _check_x_end(self) -> None:
        if "x" not in self.axes or "rotor_poles" not in self.header:
            return
        line, values = self.axes["x"]
        half_pitch_deg = 180.0 / int(self.header["rotor_poles"][1])
        if abs(values[-1] - half_pitch_deg) > _END_TOLERANCE * half_pitch_deg:
            raise self.lines.error(line, f"axis x expected to end at S = 180/rotor_poles = "
                                         f"{half_pitch_deg:.12g} deg, found {values[-1]:.12g}")

    def _check_table_shape(self, line: int, table_name: str, rows: int, cols: int) -> None:
        second = TABLES[table_name][1]
        for axis_name, count in (("x", rows), (second, cols)):
            if axis_name in self.axes and len(self.axes[axis_name][1]) != count:
                what = "rows" if axis_name == "x" else "columns"
                raise self.lines.error(line, f"{len(self.axes[axis_name][1])} {what} expected in "
                                             f"table {table_name} (length of axis {axis_name}), "
                                             f"found {count}")

    def _table(self, line: int, tokens: list[str]) -> None:
        if len(tokens) != 4:
            raise self.lines.error(line, "'table <name> <unit> <rows> <cols>' expected")
        table_name, unit, rows_token, cols_token = tokens
        if table_name not in TABLES:
            raise self.lines.error(line, f"a table name expected ({', '.join(TABLES)}), "
                                         f"found {table_name!r}")
        if table_name in self.tables:
            raise self.lines.error(line, f"table {table_name} expected only once "
                                         f"(first on line {self.tables[table_name][0]})")
        expected_unit, second = TABLES[table_name]
        if unit != expected_unit:
            raise self.lines.error(line, f"unit {expected_unit} expected for table {table_name}, "
                                         f"found {unit!r}")
        rows = _parse_positive_int(self.lines, line, rows_token, f"the rows of table {table_name}")
        cols = _parse_positive_int(self.lines, line, cols_token, f"the columns of table {table_name}")
        self._check_table_shape(line, table_name, rows, cols)
        self.table_shapes[table_name] = (line, rows, cols)
        data = np.empty((rows, cols))
        for row in range(rows):
            row_line, content = self.lines.next(
                f"{rows - row} more rows of {cols} numbers expected (table {table_name})")
            what = f"table {table_name}, row {row + 1}"
            data[row] = _parse_numbers(self.lines, row_line, content, cols, what)
            if table_name in INCREASING_TABLES:
                bad = _first_decrease(data[row])
                if bad is not None:
                    raise self.lines.error(row_line, f"{table_name} strictly increasing along "
                                                     f"axis {second} expected (row {row + 1}: "
                                                     f"value {bad + 1} <= value {bad})")
        self.tables[table_name] = (line, data)

    def _finish(self, end_line: int) -> MachineData:
        for required in ("name", "phases", "rotor_poles"):
            if required not in self.header:
                raise self.lines.error(end_line, f"a '{required}' record expected before 'end'")
        for axis_name in AXIS_UNITS:
            if axis_name not in self.axes:
                raise self.lines.error(end_line, f"axis {axis_name} expected before 'end'")
        for table_name in TABLES:
            if table_name not in self.tables:
                raise self.lines.error(end_line, f"table {table_name} expected before 'end'")
        self._check_x_end()
        for line, content in self.lines.remaining():
            raise self.lines.error(line, f"nothing but comments expected after 'end' "
                                         f"(line {end_line}), found {content.split()[0]!r}")
        axes = {n: values for n, (_, values) in self.axes.items()}
        axes["x"] = np.radians(axes["x"])
        stator = self.header.get("stator_poles")
        source = self.header.get("source")
        return make_machine_data(
            name=self.header["name"][1], phases=int(self.header["phases"][1]),
            stator_poles=int(stator[1]) if stator else None,
            rotor_poles=int(self.header["rotor_poles"][1]),
            source=source[1] if source else None, axes=axes,
            tables={n: data for n, (_, data) in self.tables.items()})


def load(path: str | Path) -> MachineData:
    """Reads and checks a srm-machine-data v1 file.

    Raises:
        MachineDataError: "<file>:<line>: <what was expected>" at the first fault
        OSError: if the file cannot be read
    """
    raw = Path(path).read_bytes()
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise MachineDataError(path, line, "ASCII text expected") from None
    return _Reader(path, text).read()


# ----------------------------------------------------------------------------------------------
# Lookups (the semantics of md_fold_position / md_lookup in fmu_src/machine/machine_data.h)


def fold_position(md: MachineData, x: float | np.ndarray) -> tuple[np.ndarray | float, np.ndarray | int]:
    """Folds a mechanical phase position (rad, any real) into [0, S].

    Returns:
        (x_folded, sign): sign is +1 on the motoring half (0..S) and -1 on the generating half
        (S..2S), the sign the torque takes; scalars for scalar input.
    """
    half_pitch = md.half_pitch
    period = 2.0 * half_pitch
    position = np.asarray(x, dtype=float)
    # the same floating-point steps as the C loader, so both fold boundary values alike
    position = position - period * np.floor(position * (1.0 / period))
    position = np.where(position < 0.0, position + period, position)
    position = np.where(position >= period, position - period, position)
    mirrored = position > half_pitch
    folded = np.where(mirrored, 2.0 * half_pitch - position, position)
    folded = np.clip(folded, 0.0, half_pitch)
    sign = np.where(mirrored, -1, 1)
    if folded.ndim == 0:
        return float(folded), int(sign)
    return folded, sign


def _cell(axis: np.ndarray, value: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cell index (clamped to the edge cells) and the fraction within it (unclamped)."""
    index = np.clip(np.searchsorted(axis, value, side="right") - 1, 0, len(axis) - 2)
    fraction = (value - axis[index]) / (axis[index + 1] - axis[index])
    return index, fraction


def lookup(md: MachineData, table_name: str, x: float | np.ndarray,
           y: float | np.ndarray) -> np.ndarray | float:
    """Bilinear lookup of a table at (x, y), vectorised over broadcastable x and y.

    x (rad) is clamped to [0, S]; outside the second axis's range the edge cell is extended
    linearly. Returns a float for scalar input.
    """
    data = md.table(table_name)
    x_axis, y_axis = md.x, md.second_axis(table_name)
    x_value = np.clip(np.asarray(x, dtype=float), x_axis[0], x_axis[-1])
    y_value = np.asarray(y, dtype=float)
    x_value, y_value = np.broadcast_arrays(x_value, y_value)
    ix, fx = _cell(x_axis, x_value)
    iy, fy = _cell(y_axis, y_value)
    low = data[ix, iy] + fy * (data[ix, iy + 1] - data[ix, iy])
    high = data[ix + 1, iy] + fy * (data[ix + 1, iy + 1] - data[ix + 1, iy])
    value = low + fx * (high - low)
    return float(value) if value.ndim == 0 else value
