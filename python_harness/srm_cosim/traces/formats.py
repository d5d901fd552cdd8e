"""How a comparison is shown: a table for the terminal, JUnit XML for CI systems (one test case
per signal), the failures as lines. The figures of the failures: srm_cosim.report.traces."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from srm_cosim.traces.compare import FileReport, SignalReport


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


def notes_line(reports: Sequence[FileReport]) -> str | None:
    """The signals only in the results (not compared), all in one line: a run folder holds every
    output, a reference case only those it checks. None when there are none."""
    files = [(r.label or "result", r.only_in_result) for r in reports if r.only_in_result]
    if not files:
        return None
    count = sum(len(names) for _, names in files)
    listed = "; ".join(f"{label}: {', '.join(names)}" for label, names in files)
    return f"note: {count} signal{'s' if count != 1 else ''} only in the result, not compared: {listed}"


def failure_lines(reports: Sequence[FileReport]) -> list[str]:
    """One line per failing signal, naming the file, the signal and the time: for a log of your
    own (the command says each failure once, in its table)."""
    return [f"{r.label}: {_message(s)}" for r in reports for s in r.failed]
