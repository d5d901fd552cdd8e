"""A comparison's failures drawn: one PNG per failing signal. The upper panel shows result and
reference (at the signal's scale they coincide), with the spans out of tolerance shaded; the lower
panel shows what the check looks at: result - reference, the tolerance band around zero and the
points outside it. The unit comes from the reference case's FMU (traces.units), else "unit unknown"."""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from srm_cosim.traces.compare import FileReport, SignalReport, band
from srm_cosim.traces.units import NONE_DECLARED, UNKNOWN, unit_of

if TYPE_CHECKING:
    from matplotlib.figure import Figure

BAD = "tab:red"


def _file_name(label: str, signal: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{Path(label).stem}_{signal}").strip("_") + ".png"


def _amount(value: float, unit: str) -> str:
    """A value with its unit as text: none after a dimensionless one ('1') or an undeclared one."""
    if unit == UNKNOWN:
        return f"{value:.3g} ({UNKNOWN})"
    return f"{value:.3g}" if unit in ("1", NONE_DECLARED) else f"{value:.3g} {unit}"


def _difference(report: FileReport, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """On the result's time grid: result - reference, the band's lower and upper edge less the
    reference, and the points out of tolerance. The band is what compare applies: +-(atol + rtol
    |y_ref|) in strict mode, the tube's edges in tube mode."""
    t, y = report.result["time"], np.asarray(report.result[name], dtype=float)
    t_ref, y_ref = report.reference["time"], np.asarray(report.reference[name], dtype=float)
    if report.mode == "tube":
        lower, upper = band(t_ref, y_ref, *report.options.tube_for(name))
        at = np.interp(t, t_ref, y_ref)
        low, high = np.interp(t, t_ref, lower) - at, np.interp(t, t_ref, upper) - at
        inside = (t >= t_ref[0]) & (t <= t_ref[-1])
    else:
        atol, rtol = report.options.strict_for(name)
        at = y_ref
        high = atol + rtol * np.abs(y_ref)
        low = -high
        inside = np.ones(len(t), dtype=bool)
    difference = y - at
    bad = inside & ((difference < low) | (difference > high) | np.isnan(y))
    return difference, low, high, bad


def failure_figure(report: FileReport, s: SignalReport) -> Figure:
    """The figure of one failing signal (both traces have it)."""
    # matplotlib (about half a second to import) only when a figure is drawn
    from matplotlib.figure import Figure

    unit = unit_of(report, s.name)
    t, y = report.result["time"], report.result[s.name]
    t_ref, y_ref = report.reference["time"], report.reference[s.name]
    difference, low, high, bad = _difference(report, s.name)
    fig = Figure(figsize=(9, 6), layout="constrained")
    value, below = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    value.plot(t_ref, y_ref, color="0.55", lw=2.4, label="reference")
    value.plot(t, y, color="tab:blue", lw=0.9, label="result")
    value.fill_between(t, 0, 1, where=bad, color=BAD, alpha=0.12, lw=0, transform=value.get_xaxis_transform())
    value.set_ylabel(f"{s.name} [{unit}]")
    value.ticklabel_format(axis="y", useOffset=False)
    # at the scale of the error a strict band of 1e-12 is a line on zero: the label says how wide it is
    widest = float(np.nanmax(np.maximum(np.abs(low), np.abs(high)))) if len(t) else 0.0
    tolerance = f"tolerance (half-width up to {_amount(widest, unit)})"
    below.fill_between(t, low, high, color="0.78", step="mid", lw=0.6, ec="0.45", label=tolerance)
    below.axhline(0.0, color="0.55", lw=0.8)
    below.plot(t, difference, color="tab:blue", lw=0.9, label="result - reference")
    below.plot(t[bad], difference[bad], "x", color=BAD, ms=4, label=f"out of tolerance ({int(bad.sum())} points)")
    below.set_ylabel(f"result - reference [{unit}]")
    below.set_xlabel("time [s]")
    value.set_title(
        f"{Path(report.label).name}: {s.name}, {s.mode} ({s.tolerance}): {s.violations} of {s.points} points out, "
        f"max error {_amount(s.max_abs, unit)} at t = {s.worst_time:.6g} s",
        fontsize=9,
    )
    handles = [h for ax in (value, below) for h in ax.get_legend_handles_labels()[0]]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8, frameon=False)
    return fig


def _drawable(reports: Sequence[FileReport]) -> Iterator[tuple[FileReport, SignalReport]]:
    """The failing signals with a curve to draw: a coverage failure ("time") or a signal missing
    from the result has none."""
    for report in reports:
        for s in report.failed:
            if s.name in report.reference and s.name in report.result:
                yield report, s


def failure_figures(reports: Sequence[FileReport]) -> list[tuple[str, Figure]]:
    """(file name, figure) per failing signal with a curve to draw."""
    return [(_file_name(report.label, s.name), failure_figure(report, s)) for report, s in _drawable(reports)]


def plot_failures(reports: Sequence[FileReport], out_dir: str | Path) -> list[Path]:
    """A PNG per failing signal in out_dir (failure_figure); the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for report, s in _drawable(reports):  # one figure at a time: a run may fail many signals
        path = out_dir / _file_name(report.label, s.name)
        failure_figure(report, s).savefig(path, dpi=100)
        written.append(path)
    return written
