"""The paper study's runs (`srm-cosim study`, docs/study.md): the points and their evaluation.

Every simulated operating point is a `StudyPoint` (a variant at a speed with extra FMU
parameters); `evaluate(points, config)` runs a list of them and returns one row of figures per
point, in order: "points in, rows out", so that a sweep engine can take the runs over.
`RunCache` keeps the rows by point, so that nothing runs twice. Built on them: the angle
searches (paper.search), the study itself (paper.study_run); the static copper-loss bound
(paper.bound) needs no simulation."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.cosim.master import Session
from srm_cosim.drive.operating_point import LOAD, plant_geometry, table_scenario
from srm_cosim.drive.run import DriveRun, run_drive
from srm_cosim.drive.scenario import DEFAULT_CONTROLLER, DEFAULT_PLANT, Profile, Scenario, default_map
from srm_cosim.errors import UserError
from srm_cosim.machine.geometry import default_stop_time
from srm_cosim.sweep import Base, Engine
from srm_cosim.sweep import Point as EnginePoint

DITC, FCS_MPTC, PWM_DITC, DPTC = 1, 2, 3, 4
DEG = math.pi / 180.0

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
class StudyPoint:
    """One run of the study: a variant at a speed; controller/plant: extra parameters over the
    variant's. (Not the sweep engine's Point, which is a Scenario with overrides: a StudyPoint
    becomes one through scenario_of and overrides_of.)"""

    variant: str
    speed_rpm: float
    controller: tuple[tuple[str, Any], ...] = ()
    plant: tuple[tuple[str, Any], ...] = ()
    tag: str = ""

    @classmethod
    def of(
        cls, variant: str, speed_rpm: float, tag: str = "", plant: dict | None = None, **controller: Any
    ) -> StudyPoint:
        return cls(
            variant, float(speed_rpm), tuple(sorted(controller.items())), tuple(sorted((plant or {}).items())), tag
        )

    @property
    def method(self) -> int:
        return VARIANTS[self.variant][0]

    def controller_parameters(self) -> dict[str, Any]:
        return {**VARIANTS[self.variant][1], **dict(self.controller)}


def overrides_of(point: StudyPoint, config: StudyConfig) -> dict[str, dict[str, Any]]:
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


def scenario_of(point: StudyPoint, config: StudyConfig) -> Scenario:
    geometry = plant_geometry(config.plant)
    stop = default_stop_time(geometry.period_time(point.speed_rpm), config.stop_periods)
    scenario = table_scenario(point.method, point.speed_rpm, stop)
    if config.load != LOAD:
        scenario = replace(scenario, load=Profile.constant(config.load))
    return scenario


def run_point(point: StudyPoint, config: StudyConfig, session: Session | None = None) -> DriveRun:
    return run_drive(
        scenario_of(point, config),
        plant=config.plant,
        controller=config.controller,
        progress=False,
        overrides=overrides_of(point, config),
        session=session,
    )


def _switching_events(method: int, duties: np.ndarray) -> float:
    """Switching events: a change of converter state per phase; for the PWM methods two edges per
    carrier period per phase with 0 < |d| < 1."""
    if method in (DITC, FCS_MPTC):
        return float(np.sum(np.abs(np.diff(duties, axis=0)) > 0))
    return float(
        2 * np.sum((np.abs(duties) > 0) & (np.abs(duties) < 1)) + np.sum(np.diff(np.sign(duties), axis=0) != 0)
    )


def row_of(point: StudyPoint, run: DriveRun) -> dict[str, Any]:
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
    switches = _switching_events(point.method, duties)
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
    points: Sequence[StudyPoint],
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
    engine: Engine, points: Sequence[StudyPoint], config: StudyConfig, progress: Callable[[int], None] | None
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


class RunCache:
    """The study's rows by point, so a search never runs the same point twice (in memory, for
    one study run; the sweep engine's Cache keeps outcomes on disk across runs)."""

    def __init__(
        self, config: StudyConfig, progress: Callable[[int], None] | None = None, engine: Engine | None = None
    ):
        self.config, self.progress, self.engine = config, progress, engine
        self.rows: dict[StudyPoint, dict] = {}

    def get(self, points: Iterable[StudyPoint]) -> list[dict]:
        points = list(points)
        todo = [p for p in dict.fromkeys(points) if p not in self.rows]
        for p, row in zip(todo, evaluate(todo, self.config, self.progress, self.engine)):
            self.rows[p] = row
        return [self.rows[p] for p in points]

    def one(self, point: StudyPoint) -> dict:
        return self.get([point])[0]


def theta_on_sweep(
    cache: RunCache, variants: Sequence[str], speeds: Sequence[float], thetas: Sequence[float]
) -> list[dict]:
    points = [
        StudyPoint.of(v, s, tag="sweep", theta_on=round(float(t), 12)) for s in speeds for v in variants for t in thetas
    ]
    return cache.get(points)


def spread(rows: Sequence[dict], key: str = "I_cu") -> float:
    values = [r[key] for r in rows]
    return max(values) - min(values)
