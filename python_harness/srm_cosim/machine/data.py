"""Reader, writer and bilinear lookups for srm-machine-data v1 files (docs/machine-data-format.md).

The generator in build_scripts/ writes through `write`; the harness and the tests read through
`load`. The reader parses the file's structure into arrays and nothing more: the format's rules
(monotone axes, tables that fit them, finite values, each record once...) are checked by one
validator, the C loader fmu_src/machine/machine_data.c, which both FMUs run on every file they
load. The lookups mirror fmu_src/machine/machine_data.h: x is clamped to [0, S], the edge cell is
extended linearly outside the second axis, positions are folded with a torque sign.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from srm_cosim.errors import UserError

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

#: tables that must be strictly increasing along their second axis (the C loader refuses a file
#: where they are not; the generator checks its resampled output against the same list)
INCREASING_TABLES = ("psi_xi", "i_xpsi")

#: attribute name of each axis in MachineData ("T" is a poor attribute name next to T_xi)
AXIS_ATTRIBUTES: dict[str, str] = {"x": "x", "i": "i", "psi": "psi", "T": "torque"}

#: the header records, each "<keyword> <value>"; the integer ones are converted
HEADER_RECORDS = ("name", "phases", "stator_poles", "rotor_poles", "source")

#: what the reader takes from a file before parsing it (the shipped files are 0.3 and 2.3 MB, a
#: table row of 2000 columns about 30 kB): beyond these a file is refused, not read into memory
MAX_FILE_BYTES = 256 << 20
MAX_LINE_CHARS = 1 << 20
_CONTROL_BYTE = re.compile(rb"[\x00-\x08\x0e-\x1f\x7f]")  # not text (tab, LF, VT, FF, CR are)


class MachineDataError(UserError):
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


def make_machine_data(
    *,
    name: str,
    phases: int,
    stator_poles: int | None,
    rotor_poles: int,
    source: str | None,
    axes: Mapping[str, np.ndarray],
    tables: Mapping[str, np.ndarray],
) -> MachineData:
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
            raise UserError(f"table {table_name} has shape {table_arrays[table_name].shape}, expected {expected}")
    return MachineData(
        name=name,
        phases=phases,
        stator_poles=stator_poles,
        rotor_poles=rotor_poles,
        source=source,
        **axis_arrays,
        **table_arrays,
    )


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
        raise UserError(f"{label} must be one non-empty line without '#': {text!r}")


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
# Reading (structure only; the C loader is the validator)


class _Records:
    """The content lines of a file (comments cut, blank lines skipped) with their numbers."""

    def __init__(self, path: str | Path, text: str) -> None:
        self.path = path
        self.size_bytes = len(text)
        raw = text.splitlines()
        self.last_line = max(len(raw), 1)
        stripped = ((number, line.split("#", 1)[0].strip()) for number, line in enumerate(raw, start=1))
        self._lines: Iterator[tuple[int, str]] = ((number, content) for number, content in stripped if content)

    def next(self, expected: str) -> tuple[int, str]:
        """The next content line; at the end of the file fails with `expected`."""
        try:
            return next(self._lines)
        except StopIteration:
            raise MachineDataError(self.path, self.last_line, expected) from None

    def numbers(self, count: int, what: str) -> np.ndarray:
        """The next line as exactly `count` numbers."""
        line, content = self.next(f"a line of {count} numbers expected ({what})")
        try:
            values = np.array([float(token) for token in content.split()])
        except ValueError:
            raise MachineDataError(self.path, line, f"numbers expected ({what}), found {content[:40]!r}") from None
        if len(values) != count:
            raise MachineDataError(self.path, line, f"{count} numbers expected ({what}), found {len(values)}")
        return values

    def integer(self, line: int, token: str, what: str) -> int:
        try:
            return int(token)
        except ValueError:
            raise MachineDataError(self.path, line, f"an integer expected for {what}, found {token!r:.40}") from None

    def size(self, line: int, tokens: Sequence[str], what: str) -> list[int]:
        """The counts a record announces (an axis's length, a table's rows and columns): each at
        least 1, and no more values in all than the file's bytes can hold (a number and a space
        each), so a record announcing a billion points is refused before anything is read."""
        counts = [self.integer(line, token, what) for token in tokens]
        if min(counts) < 1:
            raise MachineDataError(
                self.path, line, f"a positive number expected for {what}, found {' x '.join(tokens)}"
            )
        if math.prod(counts) * 2 > self.size_bytes:
            raise MachineDataError(
                self.path,
                line,
                f"{what} {' x '.join(tokens)} announces more values than the file's {self.size_bytes} bytes can hold",
            )
        return counts


Header = dict[str, tuple[int, str]]  # record -> (line, text)


def _read_records(records: _Records) -> tuple[Header, dict[str, np.ndarray], dict[str, np.ndarray], int]:
    """Every record after the first line up to `end`: the header records, the axes and the tables
    (as written, x in degrees), and the line of `end`."""
    header: Header = {}
    axes: dict[str, np.ndarray] = {}
    tables: dict[str, np.ndarray] = {}
    path = records.path
    while True:
        line, content = records.next("'end' expected")
        keyword, _, rest = content.partition(" ")
        fields = rest.split()
        if keyword == "end":
            return header, axes, tables, line
        if keyword in HEADER_RECORDS:
            header[keyword] = (line, rest.strip())
        elif keyword == "axis" and len(fields) == 3 and fields[0] in AXIS_UNITS:
            (length,) = records.size(line, fields[2:], "the axis length")
            axes[fields[0]] = records.numbers(length, f"axis {fields[0]}")
        elif keyword == "table" and len(fields) == 4 and fields[0] in TABLES:
            rows, cols = records.size(line, fields[2:], "the table size")
            tables[fields[0]] = np.array(
                [records.numbers(cols, f"table {fields[0]}, row {row + 1}") for row in range(rows)]
            ).reshape(rows, cols)
        else:
            raise MachineDataError(
                path,
                line,
                "a record expected (name, phases, stator_poles, rotor_poles, "
                "source, axis <name> <unit> <n>, table <name> <unit> <rows> "
                f"<cols>, end), found {content[:40]!r}",
            )


def _text(path: str | Path) -> str:
    """The file as ASCII text, refused (MachineDataError) when it is too large, holds binary data
    or a line longer than MAX_LINE_CHARS."""
    size = Path(path).stat().st_size
    if size > MAX_FILE_BYTES:
        raise MachineDataError(
            path,
            1,
            f"a machine-data file of at most {MAX_FILE_BYTES >> 20} MB expected, found {size / (1 << 20):.0f} MB",
        )
    raw = Path(path).read_bytes()
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as exc:
        raise MachineDataError(path, raw[: exc.start].count(b"\n") + 1, "ASCII text expected") from None
    junk = _CONTROL_BYTE.search(raw)
    if junk is not None:
        line = raw[: junk.start()].count(b"\n") + 1
        raise MachineDataError(path, line, f"ASCII text expected, found the control byte 0x{raw[junk.start()]:02x}")
    lengths = [len(line) for line in text.splitlines()] or [0]
    if max(lengths) > MAX_LINE_CHARS:
        number = next(n for n, length in enumerate(lengths, start=1) if length > MAX_LINE_CHARS)
        raise MachineDataError(
            path, number, f"a line of at most {MAX_LINE_CHARS} characters expected, found {lengths[number - 1]}"
        )
    return text


def load(path: str | Path) -> MachineData:
    """Reads a srm-machine-data v1 file into a MachineData, checking only that it parses.

    Meant for files the C loader accepts (what the FMUs ship, what the generator writes); the
    rules of the format are the C loader's to check, and a file that breaks them may read here.

    Raises:
        MachineDataError: "<file>:<line>: <what was expected>" where the text does not parse, and
            for a file over MAX_FILE_BYTES, with binary bytes, a line over MAX_LINE_CHARS or a
            record announcing more values than the file can hold (nothing of it read further)
        ValueError: if the tables do not fit their axes
        OSError: if the file cannot be read
    """
    records = _Records(path, _text(path))
    line, content = records.next(f"'{FORMAT_HEADER}' expected")
    if content.split() != FORMAT_HEADER.split():
        raise MachineDataError(path, line, f"'{FORMAT_HEADER}' expected as the first line")
    header, axes, tables, line = _read_records(records)
    missing = (
        [f"a '{name}' record" for name in ("name", "phases", "rotor_poles") if name not in header]
        + [f"axis {name}" for name in AXIS_UNITS if name not in axes]
        + [f"table {name}" for name in TABLES if name not in tables]
    )
    if missing:
        raise MachineDataError(path, line, f"{missing[0]} expected before 'end'")

    def integer(name: str) -> int:
        return records.integer(header[name][0], header[name][1], f"'{name}'")

    return make_machine_data(
        name=header["name"][1],
        phases=integer("phases"),
        stator_poles=integer("stator_poles") if "stator_poles" in header else None,
        rotor_poles=integer("rotor_poles"),
        source=header["source"][1] if "source" in header else None,
        axes={**axes, "x": np.radians(axes["x"])},
        tables=tables,
    )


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


def lookup(md: MachineData, table_name: str, x: float | np.ndarray, y: float | np.ndarray) -> np.ndarray | float:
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
