"""A comparison's failures drawn: one PNG per failing signal (result, reference, the tolerance,
the points out of it marked)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from srm_cosim.traces.compare import FileReport, band


def _file_name(label: str, signal: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{Path(label).stem}_{signal}").strip("_") + ".png"


def plot_failures(reports: Sequence[FileReport], out_dir: str | Path) -> list[Path]:
    """A PNG per failing signal: result, reference, the tube (tube mode) or the tolerance
    (strict), and the points out of tolerance marked."""
    # matplotlib (about half a second to import) only when a figure is drawn: a run with --no-plot,
    # or a command that draws nothing, does not pay for it
    from matplotlib.figure import Figure

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for report in reports:
        for s in report.failed:
            if s.name not in report.reference or s.name not in report.result:
                continue  # a coverage failure ("time") or a missing signal has no curve to draw
            t, y = report.result["time"], report.result[s.name]
            t_ref, y_ref = report.reference["time"], report.reference[s.name]
            if report.mode == "tube":
                lower, upper = band(t_ref, y_ref, *report.options.tube_for(s.name))
                low, high = np.interp(t, t_ref, lower), np.interp(t, t_ref, upper)
            else:
                atol, rtol = report.options.strict_for(s.name)
                lower, upper = y_ref - (atol + rtol * np.abs(y_ref)), y_ref + (atol + rtol * np.abs(y_ref))
                low, high = lower, upper
            bad = (y < low) | (y > high) | np.isnan(y)
            fig = Figure(figsize=(9, 4), layout="constrained")
            ax = fig.add_subplot()
            ax.fill_between(t_ref, lower, upper, color="0.85", step="mid", label="tolerance")
            ax.plot(t_ref, y_ref, color="k", lw=0.9, label="reference")
            ax.plot(t, y, color="tab:blue", lw=0.8, label="result")
            ax.plot(t[bad], y[bad], "x", color="tab:red", ms=4, label=f"out of tolerance ({int(bad.sum())})")
            ax.set_xlabel("time [s]")
            ax.set_ylabel(s.name)
            ax.ticklabel_format(useOffset=False)
            ax.set_title(f"{Path(report.label).name}: {s.name}, {s.mode} ({s.tolerance})", fontsize=9)
            ax.legend(loc="best", fontsize=8)
            path = out_dir / _file_name(report.label, s.name)
            fig.savefig(path, dpi=100)
            written.append(path)
    return written
