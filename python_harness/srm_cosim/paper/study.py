"""The paper study (`srm-cosim study`, docs/study.md): the computations. study_report.py writes
them up as a report and figures.

Every simulated operating point is a `Point` (a method at a speed with extra FMU parameters);
`evaluate(points, config)` runs a list of them and returns one row of figures per point, in order:
"points in, rows out", so that a sweep engine can take the runs over. Everything else here is
built on `evaluate`: the angle searches, the theta_on sweeps, the speed and voltage sweeps, the
model-mismatch runs. The static copper-loss bound (`copper_bound`) is an offline optimisation
over the torque sharing on the plant's own machine tables, with no simulation."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from srm_cosim.cosim.master import Session
from srm_cosim.drive.metrics import steady_window
from srm_cosim.drive.operating_point import LOAD, plant_geometry, table_scenario
from srm_cosim.drive.run import DriveRun, run_drive
from srm_cosim.drive.scenario import DEFAULT_CONTROLLER, DEFAULT_PLANT, Profile, Scenario, default_map
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import unpacked
from srm_cosim.machine.data import MachineData, load, lookup
from srm_cosim.machine.geometry import Geometry, default_stop_time
from srm_cosim.machine.speed import rpm_to_rad_per_s
from srm_cosim.sweep import Base, Engine
from srm_cosim.sweep import Point as EnginePoint

DITC, FCS_MPTC, PWM_DITC, DPTC = 1, 2, 3, 4
DEG = math.pi / 180.0
FRICTION = 0.005  # the plant's default B: the speed loop's T_avg is LOAD + B*omega

# The variants the study compares: a label, the method and the controller parameters that make it.
VARIANTS: dict[str, tuple[int, dict[str, Any]]] = {
    "DITC": (DITC, {}),
    "FCS-MPTC": (FCS_MPTC, {}),
    "PWM-DITC": (PWM_DITC, {}),
    "DPTC": (DPTC, {}),  # the spec's reading, per-period speed limit (the defaults)
    "DPTC-sym": (DPTC, {"alloc_set": 1}),
}


@dataclass(frozen=True)
class StudyConfig:
    plant: Path = DEFAULT_PLANT
    controller: Path = DEFAULT_CONTROLLER
    plant_machine: Path | None = None  # machine data of the plant (None: the file it ships)
    controller_machine: Path | None = None  # the controller's tables (None: the file it ships)
    stop_periods: int = 12
    load: float = LOAD
    # parameters a machine sets on both FMUs (srm_cosim.machine.catalogue: the FEA machine's R)
    machine_parameters: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Point:
    """One run: a variant at a speed; controller/plant: extra parameters over the variant's."""

    variant: str
    speed_rpm: float
    controller: tuple[tuple[str, Any], ...] = ()
    plant: tuple[tuple[str, Any], ...] = ()
    tag: str = ""

    @classmethod
    def of(cls, variant: str, speed_rpm: float, tag: str = "", plant: dict | None = None, **controller: Any) -> Point:
        return cls(
            variant, float(speed_rpm), tuple(sorted(controller.items())), tuple(sorted((plant or {}).items())), tag
        )

    @property
    def method(self) -> int:
        return VARIANTS[self.variant][0]

    def controller_parameters(self) -> dict[str, Any]:
        return {**VARIANTS[self.variant][1], **dict(self.controller)}


def overrides_of(point: Point, config: StudyConfig) -> dict[str, dict[str, Any]]:
    controller = point.controller_parameters()
    plant = dict(point.plant)
    for name, value in config.machine_parameters:
        controller.setdefault(name, value)
        plant.setdefault(name, value)
    if config.controller_machine is not None:
        controller.setdefault("machine_data", str(Path(config.controller_machine).resolve()))
    if config.plant_machine is not None:
        plant.setdefault("machine_data", str(Path(config.plant_machine).resolve()))
    return {"controller": controller, "plant": plant}


def scenario_of(point: Point, config: StudyConfig) -> Scenario:
    geometry = plant_geometry(config.plant)
    stop = default_stop_time(geometry.period_time(point.speed_rpm), config.stop_periods)
    scenario = table_scenario(point.method, point.speed_rpm, stop)
    if config.load != LOAD:
        scenario = replace(scenario, load=Profile.constant(config.load))
    return scenario


def run_point(point: Point, config: StudyConfig, session: Session | None = None) -> DriveRun:
    return run_drive(
        scenario_of(point, config),
        plant=config.plant,
        controller=config.controller,
        progress=False,
        overrides=overrides_of(point, config),
        session=session,
    )


def row_of(point: Point, run: DriveRun) -> dict[str, Any]:
    """The figures of one run: the table's, plus the lowest torque, the energies over the window
    (copper loss in W, efficiency E_mech/E_in) and the controller's switching count."""
    f = run.figures
    if f is None or run.window is None or run.geometry is None:
        raise UserError(f"{point}: {run.figures_note or 'no figures of merit'}")
    plant, controller = run.signals_of("plant"), run.signals_of("controller")
    assert plant is not None and controller is not None
    w = run.window
    a, b = (w.start or 0) - 1, w.stop - 1
    duration = float(plant["time"][b] - (plant["time"][a] if a >= 0 else 0.0))

    def over(name: str) -> float:
        return float(plant[name][b] - (plant[name][a] if a >= 0 else 0.0))

    E_in, E_mech, E_cu = over("E_in"), over("E_mech"), over("E_cu")
    duties = np.column_stack([controller[f"duty[{p}]"] for p in (1, 2, 3)])[w]
    # switching events: a change of converter state per phase; for the PWM methods two edges per
    # carrier period per phase with 0 < |d| < 1
    if point.method in (DITC, FCS_MPTC):
        switches = float(np.sum(np.abs(np.diff(duties, axis=0)) > 0))
    else:
        switches = float(
            2 * np.sum((np.abs(duties) > 0) & (np.abs(duties) < 1)) + np.sum(np.diff(np.sign(duties), axis=0) != 0)
        )
    T_min = float(np.min(plant["T_e_min"][w]))
    return {
        "variant": point.variant,
        "speed_rpm": point.speed_rpm,
        "tag": point.tag,
        **{k: v for k, v in point.controller},
        **{f"plant.{k}": v for k, v in point.plant},
        "T_avg": f.T_avg,
        "K_pk": f.K_pk,
        "K_rms": f.K_rms,
        "I_cu": f.I_cu,
        "i_peak": f.i_peak,
        "T_min": T_min,
        "neg_torque_share": float(np.mean(plant["T_e_min"][w] < 0.0)),
        "speed_error_rpm": f.speed_error,
        "P_cu_W": E_cu / duration,
        "efficiency": E_mech / E_in if E_in > 0 else math.nan,
        "switching_per_s": switches / duration,
        "fallback_share": run.fallback_share,
    }


def evaluate(
    points: Sequence[Point],
    config: StudyConfig,
    progress: Callable[[int], None] | None = None,
    engine: Engine | None = None,
) -> list[dict]:
    """Points in, rows out (in the points' order): in this process on one Session (instances
    reset between runs), or on the sweep's engine (a Dask cluster) when one is given; the same
    rows either way."""
    if engine is not None and not engine.serial:
        return _evaluate_on(engine, points, config, progress)
    rows = []
    with Session() as session:
        for point in points:
            rows.append(row_of(point, run_point(point, config, session)))
            if progress is not None:
                progress(1)
    return rows


def _evaluate_on(
    engine: Engine, points: Sequence[Point], config: StudyConfig, progress: Callable[[int], None] | None
) -> list[dict]:
    jobs = [EnginePoint(scenario_of(p, config), overrides_of(p, config), keep="run") for p in points]
    done = engine.run(
        Base(default_map(config.plant, config.controller)),
        jobs,
        on_row=(lambda _row: progress(1)) if progress is not None else None,
        desc="study",
    )
    rows = []
    for point, row in zip(points, done):
        if row.outcome.run is None:
            raise UserError(f"{point}: {row.outcome.message}")
        rows.append(row_of(point, row.outcome.run))
    return rows


class Cache:
    """Rows by point, so a search never runs the same point twice."""

    def __init__(
        self, config: StudyConfig, progress: Callable[[int], None] | None = None, engine: Engine | None = None
    ):
        self.config, self.progress, self.engine = config, progress, engine
        self.rows: dict[Point, dict] = {}

    def get(self, points: Iterable[Point]) -> list[dict]:
        points = list(points)
        todo = [p for p in dict.fromkeys(points) if p not in self.rows]
        for p, row in zip(todo, evaluate(todo, self.config, self.progress, self.engine)):
            self.rows[p] = row
        return [self.rows[p] for p in points]

    def one(self, point: Point) -> dict:
        return self.get([point])[0]


# ------------------------------------------------------------------------------------------------
# The static copper-loss bound


def plant_machine_data(config: StudyConfig) -> MachineData:
    if config.plant_machine is not None:
        return load(config.plant_machine)
    return load(Path(unpacked(config.plant)) / "resources" / "machine_data.txt")


def _phase_curves(md: MachineData, x: float) -> tuple[np.ndarray, np.ndarray]:
    """(T, i) along the flux axis at a motoring position x, as the plant computes them
    (bilinear on its T(x, psi) and i(x, psi) tables): linear between flux nodes, so sampling on
    the nodes plus a fine grid is exact."""
    psi_axis = md.axis("psi")
    psi = np.union1d(psi_axis, np.linspace(psi_axis[0], psi_axis[-1], 4000))
    T = np.asarray(lookup(md, "T_xpsi", x, psi))
    i = np.maximum(np.asarray(lookup(md, "i_xpsi", x, psi)), 0.0)
    # keep the rising part (T increases with flux in the motoring half)
    keep = np.concatenate([[True], np.diff(np.maximum.accumulate(T)) > 0])
    return T[keep], i[keep]


def _current_for_torque(curves: tuple[np.ndarray, np.ndarray], T: np.ndarray, i_max: float) -> np.ndarray:
    T_axis, i_axis = curves
    i = np.interp(T, T_axis, i_axis, left=0.0, right=np.inf)
    return np.where((i > i_max) | (T > T_axis[-1]), np.inf, i)


def min_copper_at(md: MachineData, theta: float, T: float, i_max: float = 10.0) -> tuple[float, list[float]]:
    """min sum i_p^2 over the torque sharings of the motoring phases with sum T_p = T, at one
    rotor angle (a phase in its generating half carries nothing: it could only subtract)."""
    S, stroke = md.half_pitch, md.stroke
    xs = [((theta - p * stroke) % (2 * S)) for p in range(md.phases)]
    motoring = [p for p, x in enumerate(xs) if 0.0 < x < S]
    shares = [0.0] * md.phases
    if not motoring:
        return math.inf, shares
    curves = {p: _phase_curves(md, xs[p]) for p in motoring}
    if len(motoring) == 1:
        p = motoring[0]
        i = float(_current_for_torque(curves[p], np.array([T]), i_max)[0])
        shares[p] = T
        return i * i, shares
    a, b = motoring[:2]

    def cost(s: float | np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        ia = _current_for_torque(curves[a], s, i_max)
        ib = _current_for_torque(curves[b], T - s, i_max)
        return ia * ia + ib * ib

    grid = np.linspace(0.0, T, 401)
    k = int(np.argmin(cost(grid)))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    res = minimize_scalar(lambda s: float(cost(s)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-9})
    s_best = float(res.x) if res.fun <= cost(grid[k]) else float(grid[k])
    shares[a], shares[b] = s_best, T - s_best
    return float(cost(s_best)), shares


def copper_bound(md: MachineData, T: float, i_max: float = 10.0, n_theta: int = 240) -> dict[str, Any]:
    """The least I_cu = sqrt(mean sum i^2) any torque sharing can reach while making exactly T
    at every angle (static: no voltage limit, no ripple), over one stroke (the pattern repeats)."""
    thetas = (np.arange(n_theta) + 0.5) / n_theta * md.stroke
    results = [min_copper_at(md, float(t), T, i_max) for t in thetas]
    isq = np.array([r[0] for r in results])
    return {
        "T": T,
        "I_cu": float(math.sqrt(np.mean(isq))),
        "theta": thetas,
        "i_sq": isq,
        "shares": np.array([r[1] for r in results]),
    }


def copper_bound_mean_torque(md: MachineData, T: float, i_max: float = 10.0, n_theta: int = 240) -> dict[str, Any]:
    """The least I_cu of any sharing whose torque only AVERAGES T over the stroke (ripple
    allowed): min mean sum i^2 s.t. mean sum T_p = T. With a multiplier mu the problem separates
    by angle and phase, min (i^2 - mu*T_p) on each phase's curve; mu is found by brentq so that
    the mean torque is T. Any drive with mean torque T, whatever its ripple, is above it."""
    from scipy.optimize import brentq

    thetas = (np.arange(n_theta) + 0.5) / n_theta * md.stroke
    S = md.half_pitch
    curves: list[tuple[int, np.ndarray, np.ndarray]] = []
    for t in thetas:
        for p in range(md.phases):
            x = (float(t) - p * md.stroke) % (2 * S)
            if 0.0 < x < S:
                T_axis, i_axis = _phase_curves(md, x)
                ok = i_axis <= i_max
                curves.append((len(curves), T_axis[ok], i_axis[ok]))

    def choice(mu: float) -> tuple[float, float]:
        T_sum = isq = 0.0
        for _, T_axis, i_axis in curves:
            k = int(np.argmin(i_axis * i_axis - mu * T_axis))
            T_sum += T_axis[k]
            isq += i_axis[k] ** 2
        return T_sum / n_theta, isq / n_theta

    mu = brentq(lambda m: choice(m)[0] - T, 1e-6, 1e3, xtol=1e-12)
    T_mean, isq = choice(mu)
    return {"T": T, "I_cu": math.sqrt(isq), "mu": mu, "T_mean": T_mean}


def operating_torque(speed_rpm: float, load: float = LOAD) -> float:
    return load + FRICTION * rpm_to_rad_per_s(speed_rpm)


HOLD = 0.01  # a run holds its operating point: T_avg and the speed within 1 % of the target


def holds_operating_point(row: dict[str, Any], load: float = LOAD) -> bool:
    """Whether a run made the operating point it was asked for (the speed loop kept the speed and
    the torque is load + friction); a run that did not is no candidate of a search and no test of
    the copper-loss bound, which is for that torque."""
    T = operating_torque(row["speed_rpm"], load)
    return abs(row["T_avg"] / T - 1.0) <= HOLD and abs(row["speed_error_rpm"]) <= HOLD * row["speed_rpm"]


def score(row: dict[str, Any], objective: str, load: float = LOAD) -> float:
    """The search objective of a run: its figure, or +inf when it does not hold the operating point."""
    return float(row[objective]) if holds_operating_point(row, load) else math.inf


def demagnetisation_angle(
    config: StudyConfig, speed: float, theta_on: float, U_dc: float = 300.0, R: float = 0.9
) -> dict:
    """Why the commutation is voltage-limited: the outgoing phase's flux at commutation start
    (carrying T alone at x_c = theta_on + stroke) and the rotor angle -U_dc takes to remove it at
    this speed, against the angle left to alignment."""
    md = plant_machine_data(config)
    x_c = theta_on + md.stroke
    T = operating_torque(speed, config.load)
    psi = float(lookup(md, "psi_xT", x_c, T))
    i = float(lookup(md, "i_xpsi", x_c, psi))
    omega = rpm_to_rad_per_s(speed)
    angle = omega * psi / (U_dc + R * i)
    return {
        "speed_rpm": speed,
        "theta_on_deg": theta_on / DEG,
        "psi_c": psi,
        "i_c": i,
        "demag_deg": angle / DEG,
        "left_deg": (md.half_pitch - x_c) / DEG,
    }


# ------------------------------------------------------------------------------------------------
# Angle searches: a grid, then a bounded scalar search (theta_on) or Nelder-Mead (DITC's two).


@dataclass
class SearchResult:
    variant: str
    speed_rpm: float
    best: dict[str, float]  # parameter -> value (rad)
    row: dict
    grid: list[tuple[dict[str, float], float]] = field(default_factory=list)  # (parameters, I_cu)
    evaluations: int = 0


POLISH_STEP = 0.25 * DEG


def polish(f: Callable[[float], float], x: float, step: float, lower: float = -math.inf, limit: int = 40) -> float:
    """The last stage of a search: move by +-step while a neighbour is strictly better, so the
    result is a local minimum at that resolution (the objective of a sampled-data simulation
    is not smooth at the 1e-5 A level, which a bounded scalar search can stop short of)."""
    for _ in range(limit):
        here = f(x)
        candidates = [(f(x + d), x + d) for d in (-step, step) if x + d >= lower]
        value, best = min(candidates)
        if not value < here:
            return x
        x = best
    return x


def search_theta_on(
    cache: Cache,
    variant: str,
    speed: float,
    grid: Sequence[float],
    extra: dict[str, Any] | None = None,
    objective: str = "I_cu",
    xatol: float = 0.02 * DEG,
) -> SearchResult:
    extra = extra or {}

    def point(theta_on: float) -> Point:
        return Point.of(variant, speed, tag="search", theta_on=round(float(theta_on), 12), **extra)

    load = cache.config.load
    rows = cache.get(point(t) for t in grid)
    values = [score(r, objective, load) for r in rows]
    k = int(np.argmin(values))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    before = len(cache.rows)

    def f(t: float) -> float:
        return score(cache.one(point(t)), objective, load)

    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    best_t = float(res.x) if res.fun <= values[k] else float(grid[k])
    best_t = polish(f, best_t, POLISH_STEP, lower=0.0)
    best_row = cache.one(point(best_t))
    return SearchResult(
        variant,
        speed,
        {"theta_on": best_t, **extra},
        best_row,
        [({"theta_on": t}, v) for t, v in zip(grid, values)],
        len(grid) + len(cache.rows) - before,
    )


def _ditc_at_off(f: Callable[[np.ndarray], float], off: float, on: float) -> float:
    return f(np.array([on, off]))


def _ditc_at_on(f: Callable[[np.ndarray], float], on: float, off: float) -> float:
    return f(np.array([on, off]))


def search_ditc(
    cache: Cache, speed: float, on_grid: Sequence[float], off_grid: Sequence[float], objective: str = "I_cu"
) -> SearchResult:
    """DITC's theta_on and theta_off: the grid, then Nelder-Mead from its best cell."""

    def point(on: float, off: float) -> Point:
        return Point.of("DITC", speed, tag="search", theta_on=round(float(on), 12), theta_off=round(float(off), 12))

    load = cache.config.load
    cells = [(on, off) for on in on_grid for off in off_grid]
    rows = cache.get(point(*c) for c in cells)
    values = [score(r, objective, load) for r in rows]
    k = int(np.argmin(values))
    before = len(cache.rows)
    step_on = (on_grid[1] - on_grid[0]) if len(on_grid) > 1 else DEG
    step_off = (off_grid[1] - off_grid[0]) if len(off_grid) > 1 else DEG

    def f(v: np.ndarray) -> float:
        on, off = float(v[0]), float(v[1])
        if not (0.0 <= on < 22.5 * DEG and on < off <= on + 30 * DEG):
            return math.inf
        return score(cache.one(point(on, off)), objective, load)

    x0 = np.array(cells[k])
    simplex = np.array([x0, x0 + [step_on / 2, 0.0], x0 + [0.0, step_off / 2]])
    res = minimize(
        f,
        x0,
        method="Nelder-Mead",
        options={"initial_simplex": simplex, "xatol": 0.02 * DEG, "fatol": 1e-5, "maxfev": 40},
    )
    best = (float(res.x[0]), float(res.x[1])) if res.fun <= values[k] else cells[k]
    for _ in range(10):  # coordinate polish, as for theta_on
        on = polish(partial(_ditc_at_off, f, best[1]), best[0], POLISH_STEP, lower=0.0)
        off = polish(partial(_ditc_at_on, f, on), best[1], POLISH_STEP)
        if (on, off) == best:
            break
        best = (on, off)
    return SearchResult(
        "DITC",
        speed,
        {"theta_on": best[0], "theta_off": best[1]},
        cache.one(point(*best)),
        [({"theta_on": c[0], "theta_off": c[1]}, v) for c, v in zip(cells, values)],
        len(cells) + len(cache.rows) - before,
    )


def neighbours(
    cache: Cache, result: SearchResult, delta: float = 0.25 * DEG, objective: str = "I_cu"
) -> list[tuple[dict, float]]:
    """The objective at the found best with each angle moved by +-delta (inside its range)."""
    out = []
    for name in [n for n in ("theta_on", "theta_off") if n in result.best]:
        for sign in (-1, 1):
            moved = dict(result.best)
            moved[name] = result.best[name] + sign * delta
            if moved["theta_on"] < 0.0:
                continue
            extra = {k: v for k, v in moved.items() if k not in ("theta_on", "theta_off")}
            angles = {k: round(float(v), 12) for k, v in moved.items() if k in ("theta_on", "theta_off")}
            out.append(
                (
                    moved,
                    score(
                        cache.one(
                            Point(
                                result.variant,
                                result.speed_rpm,
                                tuple(sorted({**extra, **angles}.items())),
                                (),
                                "search",
                            )
                        ),
                        objective,
                        cache.config.load,
                    ),
                )
            )
    return out


# ------------------------------------------------------------------------------------------------
# Sweeps


def theta_on_sweep(
    cache: Cache, variants: Sequence[str], speeds: Sequence[float], thetas: Sequence[float]
) -> list[dict]:
    points = [
        Point.of(v, s, tag="sweep", theta_on=round(float(t), 12)) for s in speeds for v in variants for t in thetas
    ]
    return cache.get(points)


def spread(rows: Sequence[dict], key: str = "I_cu") -> float:
    values = [r[key] for r in rows]
    return max(values) - min(values)


def steady_signals(run: DriveRun) -> tuple[slice, dict[str, np.ndarray], dict[str, np.ndarray]]:
    plant, controller = run.signals_of("plant"), run.signals_of("controller")
    assert plant is not None and controller is not None and run.geometry is not None
    return steady_window(plant["theta"], run.geometry.electrical_period), plant, controller


def geometry_of(config: StudyConfig) -> Geometry:
    return plant_geometry(config.plant)
