"""The paper's comparison (`srm-cosim table`): DITC, FCS-MPTC, PWM-DITC and DPTC at 200/400/800 rpm
and 5 N.m. The runs (run_all), the table's rows and its files table.md and table.csv (printed next
to the paper's figures), and several machines side by side (machines.md) with each one's static
copper-loss bound. The figure per speed: srm_cosim.report.table; the command: srm_cosim.cli.table."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from srm_cosim.cosim.master import Session
from srm_cosim.drive.metrics import steady_window
from srm_cosim.drive.operating_point import plant_geometry, table_scenario
from srm_cosim.drive.run import DriveRun, run_drive
from srm_cosim.drive.scenario import DEFAULT_CONTROLLER, DEFAULT_PLANT, METHOD_NAMES, default_map
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import unpacked
from srm_cosim.machine.catalogue import Machine
from srm_cosim.machine.data import load
from srm_cosim.machine.geometry import GeometryError, default_stop_time
from srm_cosim.paper.bound import copper_bound, operating_torque
from srm_cosim.sweep import Base, Engine, Point

# torque-control.md, "What the paper reports" (simulation): K_pk [%] and I_cu [A]
PAPER_K_PK = {
    1: {200: 39.1, 400: 42.9, 800: 58.4},
    2: {200: 38.2, 400: 41.8, 800: 53.2},
    4: {200: 17.9, 400: 29.4, 800: 38.6},
}
PAPER_I_CU = {3: {200: 4.6230, 400: 4.8113, 800: 5.2329}, 4: {200: 4.2109, 400: 4.4360, 800: 4.9058}}


def run_all(
    *,
    plant: Path = DEFAULT_PLANT,
    controller: Path = DEFAULT_CONTROLLER,
    speeds: Sequence[float] = (200.0, 400.0, 800.0),
    methods: Sequence[int] = (1, 2, 3, 4),
    stop_periods: int = 12,
    progress: bool = True,
    overrides: dict[str, dict[str, Any]] | None = None,
    kernel: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
) -> dict[tuple[int, float], DriveRun]:
    """Every (method, speed) at the paper's 5 N.m; overrides: extra parameters per FMU for every run.

    By default the runs go one after the other in this process on one Session: each FMU is
    instantiated once and reset between runs (the same results as fresh instances,
    tests/test_kernel.py); kernel: see Master. workers (a local Dask cluster) or scheduler (a
    running one) run them on the sweep's engine instead, with the same results."""
    geometry = plant_geometry(plant)
    jobs = [(m, s) for s in speeds for m in methods]
    if workers is None and scheduler is None:
        runs = {}
        with Session() as session:
            for method, speed in tqdm(jobs, desc="table", disable=not progress, leave=False):
                scenario = table_scenario(method, speed, default_stop_time(geometry.period_time(speed), stop_periods))
                runs[(method, speed)] = run_drive(
                    scenario,
                    plant=plant,
                    controller=controller,
                    progress=False,
                    overrides=overrides,
                    kernel=kernel,
                    session=session,
                )
        return runs
    points = [
        Point(
            table_scenario(m, s, default_stop_time(geometry.period_time(s), stop_periods)),
            {fmu: dict(v) for fmu, v in (overrides or {}).items()},
            {"method": m, "speed_rpm": s},
            keep="run",
        )
        for m, s in jobs
    ]
    with Engine(workers=workers, scheduler=scheduler, progress=progress, use_env=False) as engine:
        rows = engine.run(Base(default_map(plant, controller)), points, desc="table")
    runs = {}
    for (method, speed), row in zip(jobs, rows):
        if row.outcome.run is None:
            raise SimulationFailed(f"{METHOD_NAMES[method]} at {speed:g} rpm: {row.outcome.message}")
        runs[(method, speed)] = row.outcome.run
    return runs


class SimulationFailed(UserError):
    """A run of the table failed on the engine: a user error, as the serial path reports an FMU that
    refuses a --set value."""


def table_rows(runs: dict[tuple[int, float], DriveRun]) -> list[dict[str, Any]]:
    rows = []
    for (method, speed), run in sorted(runs.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        f = run.figures
        if f is None:
            raise UserError(f"{METHOD_NAMES[method]} at {speed:g} rpm: {run.figures_note or 'no figures of merit'}")
        rows.append(
            {
                "method": METHOD_NAMES[method],
                "speed_rpm": speed,
                "T_avg": f.T_avg,
                "K_pk": f.K_pk,
                "K_rms": f.K_rms,
                "I_cu": f.I_cu,
                "i_peak": f.i_peak,
                "speed_error_rpm": f.speed_error,
                "T_min": _lowest_torque(run),
                "switching_kHz": None if run.switching_hz is None else run.switching_hz / 1e3,
                "fallback_share": run.fallback_share,
                "paper_K_pk": PAPER_K_PK.get(method, {}).get(int(speed)),
                "paper_I_cu": PAPER_I_CU.get(method, {}).get(int(speed)),
            }
        )
    return rows


def electrical_period(run: DriveRun) -> float:
    if run.geometry is None:
        raise GeometryError("the table's FMUs ship no machine data: the electrical period is unknown")
    return run.geometry.electrical_period


def plant_signals(run: DriveRun) -> dict[str, np.ndarray]:
    plant = run.signals_of("plant")
    if plant is None:
        raise ValueError("the table's run recorded no plant signals")
    return plant


def _lowest_torque(run: DriveRun) -> float:
    plant = plant_signals(run)
    return float(np.min(plant["T_e_min"][steady_window(plant["theta"], electrical_period(run))]))


def fmt(value: float | None, spec: str) -> str:
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| speed [rpm] | method | T_avg [N.m] | K_pk [%] | paper K_pk | K_rms [%] | I_cu [A] | paper I_cu | "
        "peak i [A] | T_e min [N.m] | switching [kHz] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['speed_rpm']:g} | {r['method']} | {r['T_avg']:.3f} | {r['K_pk']:.1f} | "
            f"{fmt(r['paper_K_pk'], '.1f')} | {r['K_rms']:.2f} | {r['I_cu']:.4f} | "
            f"{fmt(r['paper_I_cu'], '.4f')} | {r['i_peak']:.2f} | {r['T_min']:.2f} | "
            f"{fmt(r['switching_kHz'], '.2f')} |"
        )
    return "\n".join(lines) + "\n"


def write_table(output: Path, rows: list[dict[str, Any]]) -> list[Path]:
    """table.md and table.csv of the rows in `output`."""
    output.mkdir(parents=True, exist_ok=True)
    (output / "table.md").write_text(markdown(rows))
    with (output / "table.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return [output / "table.md", output / "table.csv"]


def write_machines(
    output: Path, tables: dict[str, list[dict[str, Any]]], bounds: dict[str, dict[float, float]]
) -> Path:
    """machines.md in `output`: the machines' tables side by side with their bounds."""
    output.mkdir(parents=True, exist_ok=True)
    path = output / "machines.md"
    path.write_text(side_by_side(tables, bounds))
    return path


def merged_overrides(machine: Machine, overrides: dict[str, dict[str, Any]] | None) -> dict[str, dict[str, Any]]:
    """The machine's FMU parameters with the user's --set on top."""
    merged = machine.overrides()
    for fmu, values in (overrides or {}).items():
        merged.setdefault(fmu, {}).update(values)
    return merged


Keyed = dict[str, dict[tuple[float, str], dict[str, Any]]]  # machine label -> (speed, method) -> row
METHODS_ORDER = {name: number for number, name in METHOD_NAMES.items()}


def side_by_side(tables: dict[str, list[dict[str, Any]]], bounds: dict[str, dict[float, float]] | None = None) -> str:
    """One row per (speed, method), the figures of each machine next to each other, DPTC's
    copper-loss index against PWM-DITC's per machine and speed, and (bounds: I_cu per machine and
    speed) the static copper-loss bound with each method's distance to it."""
    keyed = {label: {(r["speed_rpm"], r["method"]): r for r in rows} for label, rows in tables.items()}
    keys = sorted({k for rows in keyed.values() for k in rows}, key=lambda k: (k[0], METHODS_ORDER.get(k[1], 9)))
    speeds = sorted({k[0] for k in keys})
    lines = _figures_side_by_side(keyed, keys) + _gains_side_by_side(keyed, speeds)
    if bounds:
        lines += _bounds_side_by_side(keyed, speeds, bounds)
    return "\n".join(lines) + "\n"


def _figures_side_by_side(keyed: Keyed, keys: list[tuple[float, str]]) -> list[str]:
    labels = list(keyed)
    head = "| speed [rpm] | method | " + " | ".join(
        f"{lab} T_avg | {lab} K_pk [%] | {lab} I_cu [A] | {lab} peak i [A]" for lab in labels
    )
    lines = [head + " |", "|---|---|" + "---|---|---|---|" * len(labels)]
    for speed, method in keys:
        cells = []
        for lab in labels:
            r = keyed[lab].get((speed, method))
            cells.append(
                " | | | " if r is None else f"{r['T_avg']:.3f} | {r['K_pk']:.1f} | {r['I_cu']:.4f} | {r['i_peak']:.2f}"
            )
        lines.append(f"| {speed:g} | {method} | " + " | ".join(cells) + " |")
    return lines


def _gains_side_by_side(keyed: Keyed, speeds: list[float]) -> list[str]:
    labels = list(keyed)
    lines = ["", "DPTC's I_cu below PWM-DITC's (the copper-loss gain), per machine:", ""]
    lines += ["| speed [rpm] | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    for speed in speeds:
        cells = []
        for lab in labels:
            pwm, dptc = keyed[lab].get((speed, METHOD_NAMES[3])), keyed[lab].get((speed, METHOD_NAMES[4]))
            cells.append("" if pwm is None or dptc is None else f"{100 * (1 - dptc['I_cu'] / pwm['I_cu']):.2f} %")
        lines.append(f"| {speed:g} | " + " | ".join(cells) + " |")
    return lines


def _bounds_side_by_side(keyed: Keyed, speeds: list[float], bounds: dict[str, dict[float, float]]) -> list[str]:
    labels = list(keyed)
    lines = [
        "",
        "The static copper-loss bound (the least I_cu of any torque sharing that makes T_load + B*omega at "
        "every angle, srm_cosim.paper.bound.copper_bound on the plant's tables) and each method's I_cu above it:",
        "",
        "| speed [rpm] | " + " | ".join(f"{lab} bound [A] | {lab} above it" for lab in labels) + " |",
        "|---|" + "---|---|" * len(labels),
    ]
    for speed in speeds:
        cells = []
        for lab in labels:
            bound = bounds.get(lab, {}).get(speed)
            if bound is None:
                cells.append(" | ")
                continue
            above = [
                f"{method} {100 * (keyed[lab][(speed, method)]['I_cu'] / bound - 1):+.2f} %"
                for method in METHODS_ORDER
                if (speed, method) in keyed[lab]
            ]
            cells.append(f"{bound:.4f} | " + ", ".join(above))
        lines.append(f"| {speed:g} | " + " | ".join(cells) + " |")
    return lines


def machine_bounds(machine: Machine, plant: Path, speeds: Sequence[float]) -> dict[float, float]:
    """The static copper-loss bound's I_cu at each speed (the paper's load plus friction) on the
    machine's plant tables (its file, or the one the plant FMU ships)."""
    data = machine.plant_data or Path(unpacked(plant)) / "resources" / "machine_data.txt"
    md = load(data)
    return {float(s): float(copper_bound(md, operating_torque(float(s)))["I_cu"]) for s in speeds}
