"""How a comparison is shown: a table for the terminal, JUnit XML for CI systems (one test case
per signal), and one PNG per failing signal (result, reference, tube, violations marked)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from srm_cosim.traces.compare import FileReport, SignalReport, band


def _when(value: float | None) -> str:
    return "" if value is None else f"{value:.6g}"


def format_table(reports: Sequence[FileReport], *, failed_only: bool = False) -> str:
    """One row per signal: verdict, largest error, where and when, first violation."""
    header = (
        "file",
        "signal",
        "verdict",
        "max abs err",
        "max rel err",
        "worst at [s]",
        "value",
        "reference",
        "first violation [s]",
        "tolerance",
    )
    rows = []
    for report in reports:
        for s in report.signals:
            if failed_only and s.passed:
                continue
            rows.append(
                (
                    report.label,
                    s.name,
                    "ok" if s.passed else f"FAIL ({s.violations}/{s.points})",
                    f"{s.max_abs:.3g}",
                    f"{s.max_rel:.3g}",
                    f"{s.worst_time:.6g}",
                    f"{s.value:.9g}",
                    f"{s.reference:.9g}",
                    _when(s.first_violation),
                    s.tolerance,
                )
            )
    widths = [max(len(str(r[k])) for r in [header, *rows]) for k in range(len(header))]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in [header, *rows]]
    total = sum(len(r.signals) for r in reports)
    bad = sum(len(r.failed) for r in reports)
    lines.append(f"{total - bad} of {total} signals pass" + (f"; {bad} fail" if bad else ""))
    return "\n".join(lines)


def write_junit(reports: Sequence[FileReport], path: str | Path) -> Path:
    """JUnit XML: a test suite per compared file, a test case per signal."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suites = ET.Element("testsuites", name="srm-cosim compare")
    for report in reports:
        suite = ET.SubElement(
            suites,
            "testsuite",
            name=report.label or "result",
            tests=str(len(report.signals)),
            failures=str(len(report.failed)),
        )
        for s in report.signals:
            case = ET.SubElement(suite, "testcase", classname=report.label or "result", name=s.name)
            if not s.passed:
                failure = ET.SubElement(case, "failure", message=_message(s))
                failure.text = (
                    f"{s.violations} of {s.points} points out of tolerance ({s.tolerance}); worst at "
                    f"t = {s.worst_time:.9g} s: {s.value:.12g} against {s.reference:.12g}"
                )
    ET.ElementTree(suites).write(path, encoding="utf-8", xml_declaration=True)
    return path


def _message(s: SignalReport) -> str:
    return (
        f"{s.name}: first out of tolerance at t = {_when(s.first_violation)} s, "
        f"max error {s.max_abs:.3g} at t = {s.worst_time:.6g} s ({s.mode}: {s.tolerance})"
    )


def failure_lines(reports: Sequence[FileReport]) -> list[str]:
    """One line per failing signal, naming the file, the signal and the time."""
    return [f"{r.label}: {_message(s)}" for r in reports for s in r.failed]


def _file_name(label: str, signal: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{Path(label).stem}_{signal}").strip("_") + ".png"


def plot_failures(reports: Sequence[FileReport], out_dir: str | Path) -> list[Path]:
    """A PNG per failing signal: result, reference, the tube (tube mode) or the tolerance
    (strict), and the points out of tolerance marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
            fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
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
            plt.close(fig)
            written.append(path)
    return written
