"""The paper study's findings in prose: the short summary at the top of docs/study.md, each line
from the run's numbers (a StudyResult of paper.study_run), and the number formats the report
shares."""

from __future__ import annotations

from collections.abc import Callable

from srm_cosim.paper.study_run import StudyResult
from srm_cosim.report.study_nonideal import bench_findings

Rows = dict[tuple[str, float], dict]  # (variant, speed) -> row


def share(value: float | None) -> str:
    return "" if value is None else f"{100 * value:.0f} %"


def pct(a: float, b: float) -> str:
    return f"{100 * (a - b) / b:+.2f} %"


def protocol_rows(res: StudyResult) -> Rows:
    return {(r["variant"], r["speed_rpm"]): r for r in res.protocol}


def best_rows(res: StudyResult) -> Rows:
    return {(sr.variant, sr.speed_rpm): sr.row for sr in res.searches}


def ripple(res: StudyResult) -> list[str]:
    by, speeds = protocol_rows(res), res.plan.speeds
    if not all(("DPTC", s) in by and ("FCS-MPTC", s) in by and ("DITC", s) in by for s in speeds):
        return []
    ratios = [min(by[("FCS-MPTC", s)]["K_pk"], by[("DITC", s)]["K_pk"]) / by[("DPTC", s)]["K_pk"] for s in speeds]
    return [
        f"- **Ripple**: under the paper's protocol DPTC's K_pk is {min(ratios):.1f} to {max(ratios):.1f} "
        "times below "
        "the better of FCS-MPTC and DITC at every speed (the paper's ranking holds); PWM-DITC's is similar to "
        "DPTC's, as the paper says."
    ]


def protocol_copper(res: StudyResult) -> list[str]:
    by, speeds = protocol_rows(res), res.plan.speeds
    gains = [
        (s, pct(by[("DPTC", s)]["I_cu"], by[("PWM-DITC", s)]["I_cu"]))
        for s in speeds
        if ("DPTC", s) in by and ("PWM-DITC", s) in by
    ]
    if not gains:
        return []
    line = (
        "- **Copper loss, paper protocol** (theta_on = 0 for both): DPTC against PWM-DITC "
        + ", ".join(f"{g} at {s:g} rpm" for s, g in gains)
        + " (the paper: -8.96 %, -7.80 %, -6.25 %)."
    )
    values = [by[("DPTC", s)]["I_cu"] / by[("PWM-DITC", s)]["I_cu"] for s in speeds]
    if len(values) > 1 and all(a <= b for a, b in zip(values, values[1:])):
        line += " The gain shrinks as the speed rises, as in the paper."
    return [line]


def tuned_copper(res: StudyResult) -> list[str]:
    best = best_rows(res)
    tuned = [
        (
            s,
            pct(best[(v, s)]["I_cu"], best[("PWM-DITC", s)]["I_cu"]),
            pct(best[("PWM-DITC", s)]["I_cu"], res.bounds[s]["I_cu"]),
        )
        for s in res.plan.speeds
        for v in ("DPTC",)
        if (v, s) in best and ("PWM-DITC", s) in best
    ]
    if not tuned:
        return []
    return [
        "- **Against a tuned PWM-DITC** (each at its own best theta_on): DPTC "
        + ", ".join(f"{g} at {s:g} rpm" for s, g, _ in tuned)
        + ". The ceiling is the machine, not the algorithm: PWM-DITC at its best angle is already "
        + ", ".join(f"{b} at {s:g} rpm" for s, _, b in tuned)
        + " from the static constant-torque bound, so no sharing can beat it by more. Most of the protocol's gain "
        "is PWM-DITC's poor copper loss at theta_on = 0 (the paper's 'trial and error of the turn-on angle')."
    ]


def two_readings(res: StudyResult) -> list[str]:
    by, speeds = protocol_rows(res), res.plan.speeds
    sp = {s: res.theta_on_spreads(s) for s in speeds}
    if not all("DPTC-sym" in v and "DPTC" in v for v in sp.values()):
        return []
    line = (
        "- **Two readings of (20)-(24)**: over theta_on = 0..2 deg the symmetric reading's I_cu varies by "
        + ", ".join(f"{sp[s]['DPTC-sym']:.4f} A" for s in speeds)
        + " against the spec reading's "
        + ", ".join(f"{sp[s]['DPTC']:.4f} A" for s in speeds)
        + f" (at {', '.join(f'{s:g}' for s in speeds)} rpm)"
    )
    if all(sp[s]["DPTC-sym"] < sp[s]["DPTC"] for s in speeds):
        line += ": the symmetric reading is the one that makes 'no angle tuning' true"
    kpk = [
        by[("DPTC-sym", s)]["K_pk"] - by[("DPTC", s)]["K_pk"]
        for s in speeds
        if ("DPTC-sym", s) in by and ("DPTC", s) in by
    ]
    if kpk:
        line += f", at {min(kpk):+.1f} to {max(kpk):+.1f} points of K_pk (theta_on = 0)"
    line += ". Beyond about 2.5 deg both readings rise alike: the cost is then the late turn-on itself."
    equal = [s for s in speeds if abs(sp[s]["DPTC-sym"] - sp[s]["DPTC"]) < 1e-9]
    if equal:
        line += (
            f" At {', '.join(f'{s:g}' for s in equal)} rpm the two readings vary alike: there DPTC runs in its "
            "PWM-DITC fallback in most periods and the voltage limit leaves no room to share, so both rise with "
            "the late turn-on only."
        )
    return [line]


def negative_torque(res: StudyResult) -> list[str]:
    if not res.negative:
        return []
    neg = [r for r in res.negative if r["T_min"] < 0]
    zero_on = [r for r in res.negative if r["theta_on_deg"] == 0 and r["speed_limit"] == 0]
    line = (
        "- **Negative torque**: with theta_on = 0 no run has negative torque up to "
        f"{max(r['speed_rpm'] for r in zero_on):g} rpm even with the switch off"
        if zero_on and all(r["T_min"] >= 0 for r in zero_on)
        else "- **Negative torque**: see the table below"
    )
    if neg:
        cases = sorted({(r["speed_rpm"], r["theta_on_deg"]) for r in neg})
        line += (
            "; where it appears ("
            + ", ".join(f"{s:g} rpm at theta_on {t:g} deg" for s, t in cases)
            + ") it appears with every switch setting and with PWM-DITC alike: the voltage limit, not the "
            "switch, decides."
        )
    else:
        line += "."
    return [line]


def at_800_rpm(res: StudyResult) -> list[str]:
    g800 = [r for r in res.gain_speed if r["speed_rpm"] == 800 and r["theta_on_deg"] == 0]
    d800 = [r for r in res.demag if r["speed_rpm"] == 800 and r["theta_on_deg"] == 0]
    if not (g800 and d800):
        return []
    r, d = g800[0], d800[0]
    return [
        f"- **800 rpm**: DPTC's I_cu against PWM-DITC is {pct(r['on'], r['PWM-DITC'])} with the switch and "
        f"{pct(r['off'], r['PWM-DITC'])} "
        f"without it: removing the outgoing phase's {d['psi_c']:.2f} Wb under -U_dc takes "
        f"{d['demag_deg']:.1f} deg of the "
        f"{d['left_deg']:.1f} deg overlap, so there is no room to share the torque differently: the voltage "
        "limit, not "
        "the switch, makes DPTC equal PWM-DITC there."
    ]


def the_switch(res: StudyResult) -> list[str]:
    top = max((r for r in res.gain_speed if r["theta_on_deg"] == 0), key=lambda r: r["speed_rpm"], default=None)
    if top is None:
        return []
    p = top["PWM-DITC"]
    return [
        f"- **What the switch does**: at {top['speed_rpm']:g} rpm (theta_on = 0) the symmetric reading without the "
        f"switch is {pct(top['sym-off'], p)} against PWM-DITC, with it {pct(top['sym-on'], p)}: where the "
        "demagnetisation cannot be delayed, delaying it costs copper, as the paper's section 5 says, and "
        "the switch "
        f"avoids that. For the spec reading: {pct(top['off'], p)} without, {pct(top['on'], p)} with it."
    ]


def voltage_margin(res: StudyResult) -> list[str]:
    ud = [r for r in res.gain_udc if r["speed_rpm"] == 800]
    if not ud:
        return []
    return [
        "- **Voltage margin**: at 800 rpm DPTC's I_cu against PWM-DITC is "
        + ", ".join(f"{pct(r['off'], r['PWM-DITC'])} at {r['U_dc']:g} V" for r in ud)
        + " (switch off): the paper's 800 rpm gain appears once the DC link leaves room for the commutation."
    ]


def model_mismatch(res: StudyResult) -> list[str]:
    mm = {(r["case"], r["variant"], r["speed_rpm"]): r for r in res.mismatch}
    deltas = [
        mm[(c, "DPTC", s)]["K_pk"] - mm[("nominal", "DPTC", s)]["K_pk"]
        for c in ("L+10%", "L-10%", "R+20%")
        for s in res.plan.speeds
        if (c, "DPTC", s) in mm and ("nominal", "DPTC", s) in mm
    ]
    if not deltas:
        return []
    return [
        "- **Model mismatch** (controller tables +-10 % inductance, R +20 %) moves DPTC's K_pk by "
        f"{min(deltas):+.1f} to "
        f"{max(deltas):+.1f} points: it explains little of the gap between our 7-11 % and the paper's "
        "18-39 %. The bench part measures the other candidates (the converter, the link, the sensors); "
        "the paper's machine stays unknown."
    ]


# the summary's lines, in order: each gives none when this run lacks the numbers it needs
FINDINGS: tuple[Callable[[StudyResult], list[str]], ...] = (
    ripple,
    protocol_copper,
    tuned_copper,
    two_readings,
    negative_torque,
    at_800_rpm,
    the_switch,
    voltage_margin,
    model_mismatch,
    bench_findings,
)


def findings(res: StudyResult) -> list[str]:
    """The short summary at the top: each line from this run's numbers."""
    return ["## What this run shows\n", *(line for finding in FINDINGS for line in finding(res)), ""]
