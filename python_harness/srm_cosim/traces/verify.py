"""`srm-cosim verify`: runs every shipped reference case that applies to the given FMUs (ours by
default) and compares it with its reference; one line per case, a summary, exit 0/1/2.

A given FMU takes a role (the plant, the controller, the model of a single-FMU case) when it
declares that role's interface in the case, whatever its model name; a closed loop runs with the
given FMUs in their roles and ours in the others."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from srm_cosim.fmi.fmu import model_description
from srm_cosim.traces.compare import FileReport, Options, SignalReport
from srm_cosim.traces.run import CaseOutcome, assign_roles, check_case, interfaces, our_fmus, usable_fmu
from srm_cosim.traces.store import REFERENCES, Case, ReferenceCaseError, find_cases


def verify(
    given: Sequence[Path] | None = None,
    references: Path = REFERENCES,
    mode: str = "strict",
    pattern: str | None = None,
) -> list[CaseOutcome]:
    """Runs the applicable cases; raises ReferenceCaseError for input verify cannot use."""
    if given is not None and not given:
        given = None
    for path in given or []:
        usable_fmu(path)
    cases = find_cases(references, pattern)
    for case in cases:
        interfaces(case)  # a malformed reference is unusable input, before anything runs
    plan = [(case, assign_roles(case, given)) for case in cases]
    plan = [(case, roles) for case, roles in plan if roles]
    if given is not None:
        used = {path for _, roles in plan if roles for path in roles.values()}
        for path in given:
            if path not in used:
                raise ReferenceCaseError(
                    f"{path}: declares the interface of no shipped case ({_closest_miss(path, cases)})"
                )
    if not plan:
        raise ReferenceCaseError(f"no case of '{references}' applies to the given FMUs")
    ours = set(our_fmus().values())
    for path in sorted({p for _, roles in plan if roles for p in roles.values()}):
        try:
            usable_fmu(path)
        except ReferenceCaseError as exc:
            hint = " (our FMUs are built by `make fmus`)" if path in ours else ""
            raise ReferenceCaseError(f"{exc}{hint}") from None
    return [check_case(case, roles, mode) for case, roles in plan if roles]


def _closest_miss(path: Path, cases: Sequence[Case]) -> str:
    """What the FMU lacks for the role it comes closest to, for the error message."""
    md = model_description(path)
    best: tuple[int, str, list[str]] | None = None
    for case in cases:
        for role, interface in interfaces(case).items():
            gaps = interface.missing(md)
            if best is None or len(gaps) < best[0]:
                best = (len(gaps), f"{role} of {case.name}", gaps)
    if best is None:
        return "no case"
    _, role, gaps = best
    shown = ", ".join(gaps[:4]) + (f" and {len(gaps) - 4} more" if len(gaps) > 4 else "")
    return f"closest: the {role}, which needs {shown}"


def outcome_line(outcome: CaseOutcome) -> str:
    """PASS/FAIL, the case, the FMUs in their roles, and the first failing signal with its time."""
    roles = ", ".join(f"{role} {path.name}" for role, path in sorted(outcome.fmus.items()))
    signals = sum(len(r.signals) for r in outcome.reports)
    points = max((s.points for r in outcome.reports for s in r.signals), default=0)
    head = f"{'PASS' if outcome.passed else 'FAIL'}  {outcome.case.name}  ({roles}; {outcome.seconds:.2f} s)"
    notes = "".join(f"; note: {note}" for note in outcome.notes)
    if outcome.error:
        return f"{head}: {outcome.error}{notes}"
    failed = [(r, s) for r in outcome.reports for s in r.failed]
    if not failed:
        return f"{head}: {signals} signals x {points} points{notes}"
    report, first = min(failed, key=lambda rs: math.inf if rs[1].first_violation is None else rs[1].first_violation)
    when = "" if first.first_violation is None else f" from t = {first.first_violation:.6g} s"
    others: dict[str, list[str]] = {}  # per FMU, the other failing signals: every one is named
    for r, s in failed:
        if s is not first:
            others.setdefault(r.label.rsplit("/", 1)[-1], []).append(s.name)
    shown = "; ".join(f"{label} {', '.join(names)}" for label, names in others.items())
    count = sum(map(len, others.values()))
    more = f"; {count} more signal(s) fail: {shown}" if others else ""
    return (
        f"{head}: {report.label.rsplit('/', 1)[-1]} {first.name} out of tolerance{when} "
        f"({first.violations}/{first.points} points, max error {first.max_abs:.3g} at t = {first.worst_time:.6g} s, "
        f"{first.tolerance}){more}{notes}"
    )


def summary(outcomes: Sequence[CaseOutcome], mode: str) -> str:
    failed = sum(not o.passed for o in outcomes)
    seconds = sum(o.seconds for o in outcomes)
    verdict = "all pass" if not failed else f"{failed} FAIL"
    return f"verify ({mode}): {len(outcomes)} cases, {len(outcomes) - failed} pass, {verdict} ({seconds:.1f} s)"


def junit_reports(outcomes: Sequence[CaseOutcome], mode: str) -> list[FileReport]:
    """The compare reports of every case, and for a case whose run failed a report with one
    failing test case "run" that carries the error, so a CI system shows it too."""
    reports: list[FileReport] = []
    for o in outcomes:
        reports += o.reports
        if o.error:
            failure = SignalReport("run", mode, False, math.inf, math.inf, 0.0, 0.0, 0.0, 0.0, 1, 0, o.error)
            reports.append(FileReport(o.case.name, [failure], {}, {}, Options(), mode))
    return reports
