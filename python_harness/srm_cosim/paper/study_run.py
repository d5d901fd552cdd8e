"""The paper study as one run (`srm-cosim study`): the parts of paper.study, paper.bound and
paper.search in order, returned as a StudyResult, with the CSVs of its rows. The report (docs/study.md)
and its figures are written from the StudyResult by srm_cosim.report (study_markdown,
study_figures). `Plan.quick()` is the reduced form the test suite runs (one speed, coarse grids)."""

from __future__ import annotations

import csv
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from srm_cosim.drive.presets import BENCH
from srm_cosim.drive.run import DriveRun, run_drive
from srm_cosim.drive.scenario import Profile, Scenario
from srm_cosim.paper.bound import (
    copper_bound,
    copper_bound_mean_torque,
    demagnetisation_angle,
    operating_torque,
    plant_machine_data,
)
from srm_cosim.paper.nonideal import EFFECTS, SIZES
from srm_cosim.paper.search import SearchResult, holds_operating_point, neighbours, search_ditc, search_theta_on
from srm_cosim.paper.study import DEG, VARIANTS, RunCache, StudyConfig, StudyPoint, run_point, spread, theta_on_sweep
from srm_cosim.sweep.engine import Engine

PROTOCOL_VARIANTS = ("DITC", "FCS-MPTC", "PWM-DITC", "DPTC", "DPTC-sym")
SWEEP_VARIANTS = ("PWM-DITC", "DPTC", "DPTC-sym")
MISMATCH_VARIANTS = ("DITC", "FCS-MPTC", "PWM-DITC", "DPTC")
COARSE_BENCH = "bench, 1024 lines"  # the bench preset with a 4096-count encoder
# the gain-against-speed columns: label, variant, speed_limit
GAIN_CASES = (
    ("on", "DPTC", 1),
    ("off", "DPTC", 0),
    ("boundary", "DPTC", 2),
    ("sym-on", "DPTC-sym", 1),
    ("sym-off", "DPTC-sym", 0),
)


@dataclass
class Plan:
    """What a study run covers; `full()` is `srm-cosim study`, `quick()` the test suite's."""

    speeds: tuple[float, ...] = (200.0, 400.0, 800.0)
    search_grid_deg: tuple[float, ...] = tuple(np.arange(0.0, 5.01, 0.5))
    ditc_on_deg: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, 4.0)
    ditc_off_deg: tuple[float, ...] = (15.0, 17.0, 19.0, 21.0)
    sweep_deg: tuple[float, ...] = tuple(np.arange(0.0, 5.01, 0.25))
    gain_speeds: tuple[float, ...] = tuple(range(200, 1201, 100))
    u_dc: tuple[float, ...] = (200.0, 250.0, 300.0, 400.0, 500.0, 600.0)
    u_dc_speeds: tuple[float, ...] = (400.0, 800.0)
    negative_speeds: tuple[float, ...] = (800.0, 1000.0, 1200.0)
    mismatch: bool = True
    bench: bool = True  # the bench preset's effects, each alone and all together (paper/nonideal.py)
    bench_sizes: tuple[float, ...] = SIZES  # each effect at these factors of its size, at bench_speed
    bench_speed: float = 400.0
    paper_figures: bool = True
    search_variants: tuple[str, ...] = ("FCS-MPTC", "PWM-DITC", "DPTC", "DPTC-sym")
    ditc_search: bool = True

    @classmethod
    def full(cls) -> Plan:
        return cls()

    @classmethod
    def quick(cls) -> Plan:
        return cls(
            speeds=(200.0,),
            search_grid_deg=(0.0, 1.0, 2.0, 3.0),
            sweep_deg=(0.0, 1.0, 2.0),
            gain_speeds=(),
            u_dc=(),
            negative_speeds=(),
            mismatch=False,
            bench_sizes=(),
            paper_figures=False,
            search_variants=("PWM-DITC", "DPTC-sym"),
            ditc_search=False,
        )


@dataclass
class PaperRuns:
    """The runs behind the figures in the paper's style (drawn by report.study_figures): phase
    torques at 200 rpm and one commutation of DPTC at 400 rpm (theta_on 2 deg), and the start-up
    with a brake step, per variant."""

    phase_torque: dict[str, DriveRun]
    commutation: DriveRun
    steps: dict[str, DriveRun]


@dataclass
class StudyResult:
    plan: Plan
    config: StudyConfig
    protocol: list[dict] = field(default_factory=list)
    bounds: dict[float, dict] = field(default_factory=dict)
    bounds_mean: dict[float, dict] = field(default_factory=dict)
    searches: list[SearchResult] = field(default_factory=list)
    neighbour_checks: list[tuple[SearchResult, list[tuple[dict, float]]]] = field(default_factory=list)
    sweep: list[dict] = field(default_factory=list)
    gain_speed: list[dict] = field(default_factory=list)
    gain_udc: list[dict] = field(default_factory=list)
    negative: list[dict] = field(default_factory=list)
    mismatch: list[dict] = field(default_factory=list)
    bench: list[dict] = field(default_factory=list)  # case = ideal, an effect's label, or bench
    bench_sizes: list[dict] = field(default_factory=list)  # effect, factor
    demag: list[dict] = field(default_factory=list)
    paper_runs: PaperRuns | None = None
    runs: int = 0
    seconds: float = 0.0

    # --- the claims the study checks about itself (test_study.py) ------------------------------

    def bound_below_every_method(self) -> list[str]:
        """Violations of "the mean-torque bound is below every method's I_cu" (must be empty)."""
        bad = []
        rows = [*self.protocol, *self.sweep, *(s.row for s in self.searches)]
        for r in rows:
            if not holds_operating_point(r, self.config.load):
                continue  # not at the bound's torque: listed by off_operating_point instead
            b = self.bounds_mean[r["speed_rpm"]]["I_cu"] if r["speed_rpm"] in self.bounds_mean else None
            if b is not None and not r["I_cu"] > b:
                bad.append(f"{r['variant']} at {r['speed_rpm']:g} rpm: I_cu {r['I_cu']:.4f} <= bound {b:.4f}")
        return bad

    def off_operating_point(self) -> list[str]:
        """The runs that did not make their operating point (T_avg or speed more than 1 % off): no
        candidate of a search, no test of the bound; a found best among them means that no angle
        of the search held the operating point."""
        rows = [*self.protocol, *self.sweep, *(s.row for s in self.searches)]
        out = []
        for r in rows:
            if not holds_operating_point(r, self.config.load):
                label = f"{r['variant']} at {r['speed_rpm']:g} rpm, theta_on {r.get('theta_on', 0.0) / DEG:.2f} deg"
                out.append(f"{label}: T_avg {r['T_avg']:.3f} N.m, speed error {r['speed_error_rpm']:.1f} rpm")
        return list(dict.fromkeys(out))

    def best_not_worse_than_neighbours(self) -> list[str]:
        bad = []
        for s, nb in self.neighbour_checks:
            for moved, value in nb:
                if value < s.row["I_cu"]:
                    bad.append(f"{s.variant} at {s.speed_rpm:g} rpm: {moved} gives {value:.5f} < {s.row['I_cu']:.5f}")
        return bad

    def theta_on_spreads(self, speed: float, max_deg: float = 2.0) -> dict[str, float]:
        """I_cu's range over theta_on in [0, max_deg] per variant (the issue's claim is about
        0..2 deg, where DPTC commutes; beyond, both readings lose alike to the late turn-on)."""
        return {
            v: spread(
                [
                    r
                    for r in self.sweep
                    if r["variant"] == v and r["speed_rpm"] == speed and r["theta_on"] <= max_deg * DEG + 1e-12
                ]
            )
            for v in SWEEP_VARIANTS
            if any(r["variant"] == v and r["speed_rpm"] == speed for r in self.sweep)
        }


# ------------------------------------------------------------------------------------------------
# The parts of the study, in the order run_study runs them


def _bounds(res: StudyResult) -> None:
    md = plant_machine_data(res.config)
    for s in res.plan.speeds:
        res.bounds[s] = copper_bound(md, operating_torque(s, res.config.load))
        res.bounds_mean[s] = copper_bound_mean_torque(md, operating_torque(s, res.config.load))


def _protocol(cache: RunCache, plan: Plan) -> list[dict]:
    """1. The paper's protocol: one geometric turn-on (theta_on = 0) for all methods."""
    variants = PROTOCOL_VARIANTS if plan.paper_figures or plan.mismatch else SWEEP_VARIANTS
    return cache.get(StudyPoint.of(v, s, tag="protocol", theta_on=0.0) for s in plan.speeds for v in variants)


def _searches(cache: RunCache, res: StudyResult) -> None:
    """2. Each method at its own best angles, with the check of its neighbours."""
    plan = res.plan
    grid = [d * DEG for d in plan.search_grid_deg]
    on, off = [d * DEG for d in plan.ditc_on_deg], [d * DEG for d in plan.ditc_off_deg]
    for s in plan.speeds:
        searches: list[Callable[[], SearchResult]] = [
            partial(search_theta_on, cache, v, s, grid) for v in plan.search_variants
        ]
        if plan.ditc_search:
            searches.append(partial(search_ditc, cache, s, on, off))
        for search in searches:  # each search, then its neighbours, before the next one
            sr = search()
            res.searches.append(sr)
            res.neighbour_checks.append((sr, neighbours(cache, sr)))


def _gain_speed_row(cache: RunCache, speed: float, theta_on: float) -> dict:
    base = cache.one(StudyPoint.of("PWM-DITC", speed, tag="gain", theta_on=theta_on))
    row = {"speed_rpm": speed, "theta_on_deg": theta_on / DEG, "PWM-DITC": base["I_cu"]}
    for label, variant, limit in GAIN_CASES:
        r = cache.one(StudyPoint.of(variant, speed, tag="gain", theta_on=theta_on, speed_limit=limit))
        row[label] = r["I_cu"]
        row[f"{label}_Tmin"] = r["T_min"]
        row[f"{label}_fallback"] = r["fallback_share"]
        row[f"{label}_Kpk"] = r["K_pk"]
    row["PWM-DITC_Tmin"] = base["T_min"]
    row["PWM-DITC_Kpk"] = base["K_pk"]
    return row


def _gain_udc_row(cache: RunCache, speed: float, u: float) -> dict:
    plant = {"U_dc": u}
    base = cache.one(StudyPoint.of("PWM-DITC", speed, tag="udc", plant=plant, U_dc=u, theta_on=0.0))
    row = {"speed_rpm": speed, "U_dc": u, "PWM-DITC": base["I_cu"]}
    for label, limit in (("on", 1), ("off", 0)):
        r = cache.one(StudyPoint.of("DPTC", speed, tag="udc", plant=plant, U_dc=u, theta_on=0.0, speed_limit=limit))
        row[label], row[f"{label}_Tmin"], row[f"{label}_fallback"] = r["I_cu"], r["T_min"], r["fallback_share"]
    return row


def _negative(cache: RunCache, plan: Plan) -> list[dict]:
    """5. The negative-torque claim: DPTC with each speed-limit setting, and PWM-DITC."""
    out = []
    for s in plan.negative_speeds:
        for theta_on in (0.0, 2 * DEG):
            for limit in (0, 1, 2):
                r = cache.one(StudyPoint.of("DPTC", s, tag="negative", theta_on=theta_on, speed_limit=limit))
                out.append({**r, "theta_on_deg": theta_on / DEG, "speed_limit": limit})
            r = cache.one(StudyPoint.of("PWM-DITC", s, tag="negative", theta_on=theta_on))
            out.append({**r, "theta_on_deg": theta_on / DEG, "speed_limit": None})
    return out


def generate_mismatch_machines(folder: Path) -> dict[str, Path]:
    """Controller tables (coarse grid) of machines with every inductance (and the aligned flux
    point) scaled by 1.1 and 0.9: the flux scales exactly by that factor. Uses the project's
    generator, build_scripts/gen_machine_data.py (in a checkout)."""
    script = Path(__file__).resolve().parents[3] / "build_scripts" / "gen_machine_data.py"
    if not script.is_file():
        raise FileNotFoundError(f"the model-mismatch part needs {script} (a checkout of srm-cosim)")
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for label, k in (("L+10%", 1.1), ("L-10%", 0.9)):
        path = folder / f"controller_{'Lplus10' if k > 1 else 'Lminus10'}.txt"
        args = ["--grid", "coarse", "--Lq", f"{0.023 * k}", "--Ld", f"{0.30 * k}", "--Lsat", f"{0.030 * k}"]
        args += ["--psim", f"{0.85 * k}", "--name", f"analytic-L{k:g}", "-o", str(path)]
        subprocess.run([sys.executable, str(script), *args], check=True, capture_output=True, text=True)
        out[label] = path
    return out


def _mismatch(cache: RunCache, plan: Plan, output: Path) -> list[dict]:
    """6. Model mismatch: the controller's tables from another machine, or another R."""
    machines = generate_mismatch_machines(output / "machines")
    cases: list[tuple[str, dict[str, Any]]] = [("nominal", {})]
    cases += [(label, {"machine_data": str(path.resolve())}) for label, path in machines.items()]
    cases += [("R+20%", {"R": 1.08})]
    out = []
    for label, extra in cases:
        for s in plan.speeds:
            for v in MISMATCH_VARIANTS:
                r = cache.one(StudyPoint.of(v, s, tag="mismatch", **extra))
                out.append({**r, "case": label})
    return out


def _bench(cache: RunCache, plan: Plan) -> tuple[list[dict], list[dict]]:
    """7. On a test bench: the ideal drive, each effect of the bench preset alone, the whole
    preset; then each effect at the plan's factors of its size."""
    cases: list[tuple[str, dict[str, Any], dict[str, Any]]] = [("ideal", {}, {})]
    cases += [(e.label, *e.settings()) for e in EFFECTS]
    cases.append(("bench", BENCH.parameters("plant"), BENCH.parameters("controller")))
    # the same bench with a 1024-line encoder, as common on a lab bench as the 2500-line one
    cases.append((COARSE_BENCH, BENCH.parameters("plant"), {**BENCH.parameters("controller"), "encoder_counts": 4096}))
    rows = [
        {**cache.one(StudyPoint.of(v, s, tag="bench", plant=plant, **controller)), "case": label}
        for label, plant, controller in cases
        for s in plan.speeds
        for v in MISMATCH_VARIANTS
    ]
    sizes = []
    for e in EFFECTS:
        for f in plan.bench_sizes:
            plant, controller = e.settings(f)
            for v in MISMATCH_VARIANTS:
                r = cache.one(StudyPoint.of(v, plan.bench_speed, tag="bench", plant=plant, **controller))
                sizes.append({**r, "case": e.label, "factor": f})
    return rows, sizes


def steps_scenario(method: int) -> Scenario:
    """Start-up from rest to 400 rpm against a 5 N.m brake, the brake 5 -> 8 N.m at 0.6 s."""
    return Scenario(
        method=method,
        speed=Profile.parse("0:400", "--speed"),
        load=Profile.parse("0:5,0.6:8", "--load"),
        stop_time=1.0,
        start_at_operating_point=False,
    )


def paper_runs(config: StudyConfig) -> PaperRuns:
    """The runs of the figures in the paper's style (not counted in the study's runs: not cached)."""
    phase_torque = {
        v: run_point(StudyPoint.of(v, 200.0, theta_on=2 * DEG), config) for v in ("PWM-DITC", "DPTC", "DPTC-sym")
    }
    commutation = run_point(StudyPoint.of("DPTC", 400.0, theta_on=2 * DEG), config)
    steps = {
        v: run_drive(
            steps_scenario(VARIANTS[v][0]),
            plant=config.plant,
            controller=config.controller,
            progress=False,
            overrides={"plant": {"load_mode": 1}},
        )
        for v in ("PWM-DITC", "DPTC")
    }
    return PaperRuns(phase_torque, commutation, steps)


def _run_parts(res: StudyResult, cache: RunCache, output: Path) -> None:
    plan, config = res.plan, res.config
    _bounds(res)
    res.protocol = _protocol(cache, plan)
    _searches(cache, res)
    # 3. I_cu and K_pk against theta_on
    res.sweep = theta_on_sweep(cache, SWEEP_VARIANTS, plan.speeds, [d * DEG for d in plan.sweep_deg])
    # 4. gain against speed and U_dc, switch on/off
    res.gain_speed = [_gain_speed_row(cache, s, t) for t in (0.0, 2 * DEG) for s in plan.gain_speeds]
    res.gain_udc = [_gain_udc_row(cache, s, u) for s in (plan.u_dc_speeds if plan.u_dc else ()) for u in plan.u_dc]
    res.negative = _negative(cache, plan)
    speeds = sorted({*plan.speeds, *plan.negative_speeds})
    res.demag = [demagnetisation_angle(config, s, t) for s in speeds for t in (0.0, 2 * DEG)]
    if plan.mismatch:
        res.mismatch = _mismatch(cache, plan, output)
    if plan.bench:
        res.bench, res.bench_sizes = _bench(cache, plan)


def run_study(
    config: StudyConfig,
    plan: Plan,
    output: Path,
    progress: bool = True,
    engine: Engine | None = None,
) -> StudyResult:
    """The whole study, its CSVs written to `output`; engine: the sweep engine to run the
    simulations on (default: in this process). The report and its figures: srm_cosim.report."""
    t0 = time.perf_counter()
    output.mkdir(parents=True, exist_ok=True)
    bar = tqdm(desc="study", unit="run", leave=False) if progress else None
    update: Callable[[int], Any] | None = bar.update if bar is not None else None
    cache = RunCache(config, update, engine)
    res = StudyResult(plan, config)
    _run_parts(res, cache, output)
    res.runs = len(cache.rows)
    if bar is not None:
        bar.close()
    if plan.paper_figures:
        res.paper_runs = paper_runs(config)
    res.seconds = time.perf_counter() - t0
    write_csv(res, output)
    return res


def write_csv(res: StudyResult, output: Path) -> None:
    for name, rows in (
        ("protocol", res.protocol),
        ("sweep", res.sweep),
        ("gain_speed", res.gain_speed),
        ("gain_udc", res.gain_udc),
        ("negative", res.negative),
        ("mismatch", res.mismatch),
        ("bench", res.bench),
        ("bench_sizes", res.bench_sizes),
        ("searches", [s.row for s in res.searches]),
    ):
        if not rows:
            continue
        keys = list(dict.fromkeys(k for r in rows for k in r))
        with (output / f"{name}.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(keys))
            w.writeheader()
            w.writerows(rows)
