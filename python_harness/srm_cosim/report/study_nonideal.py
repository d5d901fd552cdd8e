"""The study's bench part in prose and tables (docs/study.md, "On a test bench"): what each
effect of the bench preset does to K_pk, K_rms and I_cu of the four methods, their ranking,
whether DPTC's ripple reaches the paper's, and whether the methods' order survives the bench.
From the rows of paper.study_run's `_bench` (StudyResult.bench, .bench_sizes)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from statistics import mean

from srm_cosim.drive.presets import BENCH
from srm_cosim.paper.nonideal import EFFECTS
from srm_cosim.paper.study_run import COARSE_BENCH, MISMATCH_VARIANTS, StudyResult

PAPER_DPTC_K_PK = (17.9, 38.6)  # the paper's DPTC K_pk over 200..800 rpm [%]
Key = tuple[str, str, float]  # case, variant, speed


def rows_by(res: StudyResult) -> dict[Key, dict]:
    return {(r["case"], r["variant"], r["speed_rpm"]): r for r in res.bench}


@dataclass(frozen=True)
class Moved:
    """What one case does against the ideal drive: the mean change of K_pk [points] and of I_cu
    [%] over the speeds and methods, and DPTC's alone."""

    case: str
    d_kpk: float
    d_icu: float
    d_kpk_dptc: float
    d_icu_dptc: float


def moved(res: StudyResult, case: str) -> Moved | None:
    by = rows_by(res)
    keys = [(v, s) for v in MISMATCH_VARIANTS for s in res.plan.speeds]
    if not all((case, v, s) in by and ("ideal", v, s) in by for v, s in keys):
        return None

    def d(v: str, s: float, name: str) -> float:
        new, old = by[(case, v, s)][name], by[("ideal", v, s)][name]
        return new - old if name == "K_pk" else 100 * (new - old) / old

    dptc = [(v, s) for v, s in keys if v == "DPTC"]
    return Moved(
        case,
        mean(d(v, s, "K_pk") for v, s in keys),
        mean(d(v, s, "I_cu") for v, s in keys),
        mean(d(v, s, "K_pk") for v, s in dptc),
        mean(d(v, s, "I_cu") for v, s in dptc),
    )


def ranking(res: StudyResult) -> list[Moved]:
    """The effects by how far they move K_pk (mean absolute change), largest first."""
    found = [m for e in EFFECTS if (m := moved(res, e.label)) is not None]
    return sorted(found, key=lambda m: -abs(m.d_kpk))


def method_order(res: StudyResult, case: str, speed: float) -> list[str]:
    """The methods from least to most K_pk."""
    by = rows_by(res)
    present = [v for v in MISMATCH_VARIANTS if (case, v, speed) in by]
    return sorted(present, key=lambda v: by[(case, v, speed)]["K_pk"])


def dptc_cases(res: StudyResult) -> list[tuple[float, str]]:
    """DPTC's K_pk in every bench case and effect size beyond the bench's, with its label, largest first."""
    out = [(r["K_pk"], f"{r['case']} at {r['speed_rpm']:g} rpm") for r in res.bench if r["variant"] == "DPTC"]
    out += [
        (r["K_pk"], f"{r['case']} x{r['factor']:g} at {r['speed_rpm']:g} rpm")
        for r in res.bench_sizes
        if r["variant"] == "DPTC" and r["factor"] > 1
    ]
    return sorted(out, reverse=True)


def in_paper_range(res: StudyResult) -> list[tuple[float, str]]:
    return [(k, label) for k, label in dptc_cases(res) if k >= PAPER_DPTC_K_PK[0]]


def _range(res: StudyResult, case: str, variant: str) -> tuple[float, float]:
    by = rows_by(res)
    values = [by[(case, variant, s)]["K_pk"] for s in res.plan.speeds if (case, variant, s) in by]
    return min(values), max(values)


def bench_findings(res: StudyResult) -> list[str]:
    """The summary's line on the bench part."""
    order = ranking(res)
    if not order or moved(res, "bench") is None:
        return []
    lo, hi = _range(res, "bench", "DPTC")
    ilo, ihi = _range(res, "ideal", "DPTC")
    reaching = in_paper_range(res)
    survives = all(
        set(method_order(res, "bench", s)[-2:]) == set(method_order(res, "ideal", s)[-2:]) for s in res.plan.speeds
    )
    top = ", ".join(f"{m.case} ({m.d_kpk:+.1f} points)" for m in order[:3])
    paper = f"{PAPER_DPTC_K_PK[0]:g}-{PAPER_DPTC_K_PK[1]:g} %"
    largest = dptc_cases(res)[0]
    verdict = (
        f"reaches the paper's {paper} (or more) in {len(reaching)} of the cases tried, all with a coarser "
        "encoder than the preset's: " + "; ".join(f"{label} {k:.1f} %" for k, label in reaching[:4])
        if reaching and all("encoder" in label or "lines" in label for _, label in reaching)
        else f"reaches the paper's {paper} (or more) in: "
        + "; ".join(f"{label} {k:.1f} %" for k, label in reaching[:4])
        if reaching
        else f"stays below the paper's {paper} in every case tried (at most {largest[0]:.1f} %, {largest[1]})"
    )
    return [
        f"- **On a test bench** (`--preset bench`: IGBT drops and dead time, switching energy, a soft link, "
        f"real current sensors and an encoder) DPTC's K_pk is {lo:.1f} to {hi:.1f} % (ideal {ilo:.1f} to "
        f"{ihi:.1f} %); what moves ripple most: {top}. DPTC's K_pk {verdict}. DITC and FCS-MPTC keep "
        + ("the two highest ripples at every speed: the ranking survives." if survives else "their places in part.")
    ]


def _table(res: StudyResult, name: str, fmt: str) -> list[str]:
    cases = ["ideal", *(e.label for e in EFFECTS), "bench", COARSE_BENCH]
    by = rows_by(res)
    lines = [
        "| speed | method | " + " | ".join(cases) + " |",
        "|---|---|" + "---|" * len(cases),
    ]
    for s in res.plan.speeds:
        for v in MISMATCH_VARIANTS:
            if not all((c, v, s) in by for c in cases):
                continue
            lines.append(f"| {s:g} | {v} | " + " | ".join(format(by[(c, v, s)][name], fmt) for c in cases) + " |")
    return [*lines, ""]


def _preset_table() -> list[str]:
    lines = ["| effect | FMU | parameter | bench value | where it comes from |", "|---|---|---|---|---|"]
    for e in EFFECTS:
        for role, names in (("plant", e.plant), ("controller", e.controller)):
            table = BENCH.plant if role == "plant" else BENCH.controller
            for name in names:
                lines.append(f"| {e.label} | {role} | `{name}` | {table[name].value:g} | {table[name].source} |")
    return [*lines, ""]


def bench_section(res: StudyResult, figure: Path | None) -> list[str]:
    if not res.bench:
        return []
    lines = [
        "## On a test bench: converter, DC link and sensor non-idealities\n",
        "The FMUs' ideal drive (lossless switches, a stiff link, exact samples) against the bench preset "
        "(`srm-cosim run --preset bench`, drive/presets.py) and each of its effects alone "
        "(paper/nonideal.py). Default angles, the paper's operating points, the figures as above. The plant models "
        "the converter, the link and the current sensor's bandwidth (docs/plant.md), the controller the "
        "sampling chain (docs/controller.md).\n",
        *_preset_table(),
        "K_pk [%]:\n",
        *_table(res, "K_pk", ".1f"),
        "K_rms [%]:\n",
        *_table(res, "K_rms", ".2f"),
        "I_cu [A]:\n",
        *_table(res, "I_cu", ".4f"),
        "What moves ripple and copper loss, against the ideal drive (mean over the speeds and the four methods; "
        "DPTC alone in the last two columns), largest K_pk change first:\n",
        "| effect | K_pk [points] | I_cu [%] | DPTC K_pk [points] | DPTC I_cu [%] |",
        "|---|---|---|---|---|",
    ]
    everything = moved(res, "bench")
    for m in [*ranking(res), *([everything] if everything else [])]:
        lines.append(f"| {m.case} | {m.d_kpk:+.2f} | {m.d_icu:+.2f} | {m.d_kpk_dptc:+.2f} | {m.d_icu_dptc:+.2f} |")
    lines.append("")
    reaching = in_paper_range(res)
    lines.append(
        f"DPTC's K_pk at or above the paper's lowest, {PAPER_DPTC_K_PK[0]:g} % (each effect alone up to "
        "4 times its bench size, the whole preset, the preset with a 1024-line encoder): "
        + ("; ".join(f"{label} {k:.1f} %" for k, label in reaching) if reaching else "in no case")
        + ".\n"
    )
    lines.append("The methods from least to most K_pk:\n")
    lines += ["| speed | ideal | bench |", "|---|---|---|"]
    for s in res.plan.speeds:
        lines.append(
            f"| {s:g} | {', '.join(method_order(res, 'ideal', s))} | {', '.join(method_order(res, 'bench', s))} |"
        )
    lines.append("")
    if figure is not None and res.bench_sizes:
        lines.append(f"![K_pk against the size of each bench effect]({figure})\n")
    return lines
