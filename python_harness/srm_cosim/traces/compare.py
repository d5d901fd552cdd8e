"""Compares result traces with reference traces (FMPy CSV layout: "time" first, names as in the
model description), per signal, with the tolerances the reference's own options file declares.

Two modes (docs/reference-traces.md):
- strict: the same time grid; a point passes when |y - y_ref| <= atol + rtol * |y_ref|. For the
  same build on the same platform, where a run is deterministic.
- tube: a band around the reference, widened by a time half-width dt (the band at t spans the
  reference's extremes over [t - dt, t + dt]) and a value half-width dy; the result may have its
  own time grid. For another compiler, platform or importer, after fmpy.util.validate_signal but
  on the reference's own samples (no resampling that could hide a PWM-scale difference) and
  with widths per signal rather than fractions of the range.

The options file `<X>_ref.opt` next to `<X>_ref.csv` holds the FMI cross-check keys and our
per-signal lines (`Strict, <pattern>, <atol>, <rtol>`, `Tube, <pattern>, <dt>, <dy>`,
`StartValue, <variable>, <value>`); in patterns only * and ? are wildcards."""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from srm_cosim.errors import UserError

MODES = ("strict", "tube")
REFERENCE_SUFFIX = "_ref"
RESULT_SUFFIXES = ("", "_out")


class CompareInputError(UserError):
    """Input that cannot be compared at all (a missing file, no common signals, disjoint time
    ranges, a malformed options file); the message names the thing."""


# ---------------------------------------------------------------------------------- options
@dataclass
class Options:
    """A reference's options: the cross-check keys and the per-signal tolerances."""

    start_time: float = 0.0
    stop_time: float = 0.0
    step_size: float = 0.0
    rel_tol: float = 1e-6
    strict: list[tuple[str, float, float]] = field(default_factory=list)  # (pattern, atol, rtol)
    tube: list[tuple[str, float, float]] = field(default_factory=list)  # (pattern, dt [s], dy)
    start_values: dict[str, float | int | str] = field(default_factory=dict)

    def strict_for(self, signal: str) -> tuple[float, float]:
        """(atol, rtol) of the first Strict line matching the signal; (0, 0) when none does."""
        return next(((a, r) for p, a, r in self.strict if matches(p, signal)), (0.0, 0.0))

    def tube_for(self, signal: str) -> tuple[float, float]:
        """(dt, dy) of the first Tube line matching the signal; (0, 0) when none does."""
        return next(((t, y) for p, t, y in self.tube if matches(p, signal)), (0.0, 0.0))


def matches(pattern: str, name: str) -> bool:
    """A signal-name pattern: * any run of characters, ? one character, everything else literal
    (so `i[*]` matches `i[1]`: brackets are part of FMI array names, not character classes)."""
    regex = "".join(".*" if ch == "*" else "." if ch == "?" else re.escape(ch) for ch in pattern)
    return re.fullmatch(regex, name) is not None


_KEYS = {"StartTime": "start_time", "StopTime": "stop_time", "StepSize": "step_size", "RelTol": "rel_tol"}


def _number(text: str, where: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CompareInputError(f"{where}: {what} must be a number, got '{text}'") from None
    if not math.isfinite(value):
        raise CompareInputError(f"{where}: {what} must be finite, got '{text}'")
    return value


def _start_value(text: str) -> float | int | str:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def read_options(path: str | Path) -> Options:
    """Reads an options file; each fault names the file and line."""
    path = Path(path)
    if not path.is_file():
        raise CompareInputError(f"options file '{path}' does not exist")
    options = Options()
    for number, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        where = f"{path}:{number}"
        fields = [f.strip() for f in line.split(",")]
        key = fields[0]
        if key in _KEYS and len(fields) == 2:
            setattr(options, _KEYS[key], _number(fields[1], where, key))
        elif key in ("Strict", "Tube") and len(fields) == 4 and fields[1]:
            first, second = (_number(f, where, f"{key} {fields[1]} width") for f in fields[2:])
            if first < 0 or second < 0:
                raise CompareInputError(f"{where}: {key} widths must be >= 0, got {first}, {second}")
            (options.strict if key == "Strict" else options.tube).append((fields[1], first, second))
        elif key == "StartValue" and len(fields) == 3 and fields[1]:
            options.start_values[fields[1]] = _start_value(fields[2])
        else:
            raise CompareInputError(
                f"{where}: expected 'StartTime|StopTime|StepSize|RelTol, <number>', 'Strict|Tube, <pattern>, "
                f"<number>, <number>' or 'StartValue, <variable>, <value>', got '{raw.strip()}'"
            )
    return options


def write_options(path: str | Path, options: Options, comment: str = "") -> Path:
    """Writes an options file that read_options reads back to the same Options."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"# {text}" for text in comment.splitlines()]
    lines += [f"{key}, {getattr(options, attr)!r}" for key, attr in _KEYS.items()]
    lines += [f"StartValue, {name}, {value!r}" for name, value in options.start_values.items()]
    lines += [f"Strict, {p}, {a!r}, {r!r}" for p, a, r in options.strict]
    lines += [f"Tube, {p}, {t!r}, {y!r}" for p, t, y in options.tube]
    path.write_text("\n".join(lines) + "\n")
    return path


# ---------------------------------------------------------------------------------- traces
def read_trace(path: str | Path) -> dict[str, np.ndarray]:
    """A CSV in FMPy layout as named float arrays ("time" first); faults name the file and line."""
    path = Path(path)
    if not path.is_file():
        raise CompareInputError(f"trace '{path}' does not exist")
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows or not rows[0]:
        raise CompareInputError(f'{path}: empty file, expected a header line starting with "time"')
    names = [n.strip() for n in rows[0]]
    if names[0] != "time":
        raise CompareInputError(f"{path}:1: the first column must be 'time', got '{names[0]}'")
    if len(set(names)) != len(names):
        raise CompareInputError(f"{path}:1: a column name appears twice")
    data = np.empty((len(rows) - 1, len(names)))
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(names):
            raise CompareInputError(f"{path}:{number}: {len(row)} values for {len(names)} columns")
        try:
            data[number - 2] = [float(v) for v in row]
        except ValueError:
            raise CompareInputError(f"{path}:{number}: expected numbers, got {row[:4]}") from None
    if len(data) == 0:
        raise CompareInputError(f"{path}: no data rows")
    if np.any(np.diff(data[:, 0]) < 0):
        raise CompareInputError(f"{path}: time must not decrease")
    return {name: data[:, k] for k, name in enumerate(names)}


# ---------------------------------------------------------------------------------- reports
@dataclass
class SignalReport:
    """One signal's comparison: errors at the worst point and the first violation."""

    name: str
    mode: str
    passed: bool
    max_abs: float  # largest |y - y_ref| (strict) or distance outside the band (tube)
    max_rel: float  # max_abs relative to the reference's largest magnitude
    worst_time: float
    value: float  # the result's value at the worst point
    reference: float  # the reference's value (strict) or the nearest band edge (tube) there
    first_violation: float | None  # time of the first point out of tolerance
    violations: int
    points: int
    tolerance: str  # what it was compared with, e.g. "atol 1e-12, rtol 1e-10"


@dataclass
class FileReport:
    label: str
    signals: list[SignalReport]
    result: dict[str, np.ndarray] = field(repr=False)
    reference: dict[str, np.ndarray] = field(repr=False)
    options: Options = field(repr=False)
    mode: str = "strict"
    only_in_result: list[str] = field(default_factory=list)  # signals the reference lacks: not compared
    units: dict[str, str] = field(default_factory=dict)  # per signal, from the case's FMU; none: unit unknown
    reference_path: Path | None = None  # the reference file (compare_paths): traces.units finds its FMU

    @property
    def notes(self) -> list[str]:
        """A line per signal only in the result (formats.notes_line says them all in one)."""
        return [f"{self.label or 'result'}: {n} is only in the result" for n in self.only_in_result]

    @property
    def passed(self) -> bool:
        return all(s.passed for s in self.signals)

    @property
    def failed(self) -> list[SignalReport]:
        return [s for s in self.signals if not s.passed]


def _strict(name: str, t: np.ndarray, y: np.ndarray, y_ref: np.ndarray, atol: float, rtol: float) -> SignalReport:
    error = np.abs(y - y_ref)
    bad = ~(error <= atol + rtol * np.abs(y_ref))  # NaN fails too
    scale = float(np.max(np.abs(y_ref))) if len(y_ref) else 0.0
    k = int(np.argmax(np.where(np.isnan(error), np.inf, error)))
    first = float(t[np.argmax(bad)]) if bad.any() else None
    return SignalReport(
        name,
        "strict",
        not bad.any(),
        float(error[k]),
        float(error[k]) / scale if scale else 0.0,
        float(t[k]),
        float(y[k]),
        float(y_ref[k]),
        first,
        int(bad.sum()),
        len(y),
        f"atol {atol:g}, rtol {rtol:g}",
    )


def band(t_ref: np.ndarray, y_ref: np.ndarray, dt: float, dy: float) -> tuple[np.ndarray, np.ndarray]:
    """The tube's lower and upper edge at each reference sample: the reference's extremes over
    [t - dt, t + dt], widened by dy."""
    lo = np.searchsorted(t_ref, t_ref - dt * (1 + 1e-12), side="left")
    hi = np.searchsorted(t_ref, t_ref + dt * (1 + 1e-12), side="right")
    width = int(np.max(hi - lo)) if len(t_ref) else 1
    lower, upper = y_ref.copy(), y_ref.copy()
    index = np.arange(len(t_ref))
    for offset in range(-width, width + 1):  # windows are short: a few samples either side
        j = np.clip(index + offset, 0, len(t_ref) - 1)
        inside = (j >= lo) & (j < hi)
        lower = np.where(inside, np.minimum(lower, y_ref[j]), lower)
        upper = np.where(inside, np.maximum(upper, y_ref[j]), upper)
    return lower - dy, upper + dy


def _tube(
    name: str, t: np.ndarray, y: np.ndarray, t_ref: np.ndarray, y_ref: np.ndarray, dt: float, dy: float
) -> SignalReport:
    lower, upper = band(t_ref, y_ref, dt, dy)
    inside = (t >= t_ref[0]) & (t <= t_ref[-1])
    low, high = np.interp(t, t_ref, lower), np.interp(t, t_ref, upper)
    outside = np.where(y < low, low - y, np.where(y > high, y - high, 0.0))
    outside = np.where(np.isnan(y), np.inf, outside)
    bad = inside & (outside > 0)
    scale = float(np.max(np.abs(y_ref)))
    k = int(np.argmax(np.where(inside, outside, -1.0)))
    edge = float(low[k] if y[k] < low[k] else high[k])
    first = float(t[np.argmax(bad)]) if bad.any() else None
    return SignalReport(
        name,
        "tube",
        not bad.any(),
        float(outside[k]),
        float(outside[k]) / scale if scale else 0.0,
        float(t[k]),
        float(y[k]),
        edge,
        first,
        int(bad.sum()),
        int(inside.sum()),
        f"dt {dt:g} s, dy {dy:g}",
    )


def _coverage(t: np.ndarray, t_ref: np.ndarray) -> list[SignalReport]:
    """A result that stops early (or starts late) fails on "time": the tube only checks what is there."""
    step = float(np.min(np.diff(t_ref))) if len(t_ref) > 1 else 0.0
    gaps = [
        (t_ref[0], t[0]) if t[0] > t_ref[0] + step else None,
        (t[-1], t_ref[-1]) if t[-1] < t_ref[-1] - step else None,
    ]
    return [
        SignalReport(
            "time",
            "tube",
            False,
            float(b - a),
            0.0,
            float(a),
            float(a),
            float(b),
            float(a),
            1,
            len(t),
            f"the result must cover the reference's {t_ref[0]:g}..{t_ref[-1]:g} s",
        )
        for a, b in (g for g in gaps if g is not None)
    ] + _sparse(t, t_ref)


def _sparse(t: np.ndarray, t_ref: np.ndarray) -> list[SignalReport]:
    """A result sampled much more coarsely than the reference fails on "time" too: the tube checks
    the result's samples only, and two samples at the ends would pass anything in between."""
    ref_step = float(np.max(np.diff(t_ref))) if len(t_ref) > 1 else 0.0
    inside = t[(t >= t_ref[0]) & (t <= t_ref[-1])]
    gaps = np.diff(inside) if len(inside) > 1 else np.array([t_ref[-1] - t_ref[0]])
    k = int(np.argmax(gaps))
    if len(inside) > 1 and gaps[k] <= 1.5 * ref_step * (1 + 1e-9):
        return []
    start = float(inside[k]) if len(inside) > 1 else float(t_ref[0])
    return [
        SignalReport(
            "time",
            "tube",
            False,
            float(gaps[k]),
            0.0,
            start,
            start,
            start + float(gaps[k]),
            start,
            1,
            len(inside),
            f"the result must be sampled at least as often as the reference (every {ref_step:g} s)",
        )
    ]


def select(names: Iterable[str], patterns: Sequence[str] | None) -> list[str]:
    """The names that match any of the patterns (all when patterns is None or empty)."""
    names = list(names)
    return names if not patterns else [n for n in names if any(matches(p, n) for p in patterns)]


def compare_traces(
    result: dict[str, np.ndarray],
    reference: dict[str, np.ndarray],
    options: Options,
    mode: str = "strict",
    signals: Sequence[str] | None = None,
    label: str = "",
) -> FileReport:
    """Compares every signal both traces have (or those `signals` patterns select)."""
    if mode not in MODES:
        raise CompareInputError(f"--mode: expected one of {', '.join(MODES)}, got '{mode}'")
    common = [n for n in reference if n != "time" and n in result]
    if not common:
        raise CompareInputError(f"{label or 'result'}: no signals in common with the reference")
    chosen = select(common, signals)
    t, t_ref = result["time"], reference["time"]
    if t[0] > t_ref[-1] or t[-1] < t_ref[0]:
        raise CompareInputError(
            f"{label or 'result'}: time ranges do not overlap (result {t[0]:g}..{t[-1]:g} s, "
            f"reference {t_ref[0]:g}..{t_ref[-1]:g} s)"
        )
    if mode == "strict" and (len(t) != len(t_ref) or np.any(np.abs(t - t_ref) > 1e-12 * max(1.0, abs(t_ref[-1])))):
        raise CompareInputError(
            f"{label or 'result'}: strict mode needs the reference's time grid ({len(t_ref)} "
            f"points {t_ref[0]:g}..{t_ref[-1]:g} s), the result has {len(t)} points "
            f"{t[0]:g}..{t[-1]:g} s: use --mode tube"
        )
    reports = []
    for name in chosen:
        y, y_ref = np.asarray(result[name], dtype=float), np.asarray(reference[name], dtype=float)
        if mode == "strict":
            reports.append(_strict(name, t, y, y_ref, *options.strict_for(name)))
        else:
            reports.append(_tube(name, t, y, t_ref, y_ref, *options.tube_for(name)))
    if mode == "tube":
        reports += _coverage(t, t_ref)
    # a signal the reference has and the result lacks fails: a result without i[1] checks nothing of i[1]
    for name in select([n for n in reference if n != "time" and n not in result], signals):
        reports.append(
            SignalReport(
                name,
                mode,
                False,
                math.inf,
                math.inf,
                float(t_ref[0]),
                math.nan,
                math.nan,
                float(t_ref[0]),
                len(t_ref),
                len(t_ref),
                "missing in the result",
            )
        )
    only = sorted(set(result) - set(reference) - {"time"})
    return FileReport(label, reports, result, reference, options, mode, only)


# ---------------------------------------------------------------------------------- files and folders
def options_of(reference: Path) -> Options:
    """The options next to a reference `X_ref.csv` (`X_ref.opt`), or exact equality if none."""
    opt = reference.with_suffix(".opt")
    return read_options(opt) if opt.is_file() else Options()


def _result_for(reference: Path, folder: Path) -> Path | None:
    stem = reference.stem[: -len(REFERENCE_SUFFIX)] if reference.stem.endswith(REFERENCE_SUFFIX) else reference.stem
    return next((folder / f"{stem}{s}.csv" for s in RESULT_SUFFIXES if (folder / f"{stem}{s}.csv").is_file()), None)


def pairs(result: Path, reference: Path) -> list[tuple[Path, Path]]:
    """(result file, reference file) pairs: two files, or every `*_ref.csv` under a reference
    folder with its result at the same relative place (`X.csv` or `X_out.csv`)."""
    if not reference.exists():
        raise CompareInputError(f"reference '{reference}' does not exist")
    if not result.exists():
        raise CompareInputError(f"result '{result}' does not exist")
    if reference.is_file():
        if result.is_dir():
            found = _result_for(reference, result)
            if found is None:
                raise CompareInputError(
                    f"{result}: no result for {reference.name} (expected "
                    f"{' or '.join(reference.stem.removesuffix('_ref') + s + '.csv' for s in RESULT_SUFFIXES)})"
                )
            return [(found, reference)]
        return [(result, reference)]
    if result.is_file():
        raise CompareInputError(f"reference '{reference}' is a folder: give a result folder too, not '{result}'")
    references = sorted(reference.rglob(f"*{REFERENCE_SUFFIX}.csv"))
    if not references:
        raise CompareInputError(f"reference folder '{reference}' holds no *_ref.csv")
    matched = []
    for ref in references:
        found = _result_for(ref, result / ref.parent.relative_to(reference))
        if found is None:
            raise CompareInputError(f"{result}: no result for {ref.relative_to(reference)}")
        matched.append((found, ref))
    return matched


def compare_paths(
    result: str | Path, reference: str | Path, mode: str = "strict", signals: Sequence[str] | None = None
) -> list[FileReport]:
    """Compares result and reference files, or folders of them; options from each `X_ref.opt`."""
    reports = []
    for res, ref in pairs(Path(result), Path(reference)):
        report = compare_traces(read_trace(res), read_trace(ref), options_of(ref), mode, signals, label=str(res))
        report.reference_path = ref
        reports.append(report)
    if not any(r.signals for r in reports):
        chosen = " ".join(signals or [])
        raise CompareInputError(f"--signals {chosen}: no signal that result and reference share matches")
    return [r for r in reports if r.signals]
