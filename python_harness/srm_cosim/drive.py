"""Runs one scenario of the drive through the master and computes its figures of merit:
the function behind `srm-cosim run`, importable for scripted sweeps."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .connections import ConnectionMap, MapError
from .fmu import model_description
from .geometry import Geometry, default_stop_time, plot_window
from .master import InputSignal, Master
from .metrics import Figures, figures_of_merit, steady_window, switching_frequency
from .results import Result
from .scenario import METHOD_NAMES, Scenario, default_map
from .units import rpm_to_rad_per_s

SLOWEST_RPM_FOR_RUN_LENGTH = 50.0  # below this the default run length stops growing


@dataclass
class DriveRun:
    scenario: Scenario
    result: Result
    geometry: Geometry | None
    figures: Figures | None
    switching_hz: float | None
    fallback_share: float | None  # share of periods DPTC spent in its PWM-DITC fallback

    @property
    def label(self) -> str:
        return METHOD_NAMES.get(self.scenario.method, str(self.scenario.method))


def machine_geometry(cmap: ConnectionMap) -> Geometry | None:
    """The geometry of the first machine data shipped by the map's FMUs, the plant's first."""
    names = sorted(cmap.fmus, key=lambda name: name != "plant")
    for name in names:
        path = cmap.fmus[name].path
        geometry = Geometry.of_fmu(path) if path.is_file() else None
        if geometry is not None:
            return geometry
    return None


def run_length(speed_rpm: float, geometry: Geometry, step: float = 1e-4) -> float:
    """The default stop time of a run at a speed: 12 electrical periods, at least 0.2 s."""
    return default_stop_time(geometry.period_time(max(abs(speed_rpm), SLOWEST_RPM_FOR_RUN_LENGTH)), step=step)


def run_drive(
    scenario: Scenario,
    *,
    plant: Path | None = None,
    controller: Path | None = None,
    cmap: ConnectionMap | None = None,
    coupling: str | None = None,
    overrides: dict[str, dict[str, Any]] | None = None,
    decimation: int = 1,
    progress: bool | None = None,
    record: Mapping[str, Sequence[str]] | None = None,
    allow_unit_mismatch: bool = False,
    apply_scenario: bool = True,
) -> DriveRun:
    """Couples plant and controller (the default map, or cmap) and runs the scenario.

    overrides: extra parameters per FMU name, applied over the scenario's ("--set").
    record: per FMU name, the outputs to record (default: every output).
    allow_unit_mismatch: see Master ("--allow-unit-mismatch").
    apply_scenario: False when the map carries every parameter and input value itself (an SSP:
    `srm-cosim run --ssp`); the scenario then gives only the run length, step and figures."""
    if cmap is None:
        kwargs = {k: v for k, v in (("plant", plant), ("controller", controller)) if v is not None}
        cmap = default_map(**kwargs)
    if apply_scenario:
        inputs, params = scenario_settings(cmap, scenario, coupling)
    else:  # only the ideal coupling's switch, where the map leaves it to us
        ideal = {"controller": {"delay_compensation": False}} if coupling == "gauss-seidel" else {}
        inputs, params = _applicable(cmap, [], ideal)
    driven = {(s.fmu, s.variable) for s in inputs}
    for name, extra in (overrides or {}).items():
        for variable in extra:
            if (name, variable) in driven:
                raise MapError(
                    f"--set {name}.{variable}: this input follows the scenario's speed or load; give it "
                    "with --speed or --load instead"
                )
    for name, extra in (overrides or {}).items():
        params.setdefault(name, {}).update(extra)
    params = {name: values for name, values in params.items() if name in cmap.fmus}
    master = Master(
        cmap,
        coupling=coupling,
        step_size=scenario.step_size,
        inputs=inputs,
        overrides=params,
        decimation=decimation,
        progress=progress,
        record=record,
        allow_unit_mismatch=allow_unit_mismatch,
    )
    result = master.run(scenario.stop_time)
    return summarize(scenario, result, machine_geometry(cmap), decimation)


def scenario_settings(
    cmap: ConnectionMap, scenario: Scenario, coupling: str | None = None
) -> tuple[list[InputSignal], dict[str, dict[str, Any]]]:
    """What the scenario sets on the map's FMUs: its input signals and its parameters per FMU.

    Each FMU takes the scenario's signals and settings only where it has them (a swapped-in
    controller may have no `method`), and not where the map itself connects an input or gives
    the value. Returns (inputs, parameters per FMU name)."""
    params = {"plant": scenario.plant_parameters(), "controller": scenario.controller_parameters()}
    if coupling == "gauss-seidel":
        params["controller"]["delay_compensation"] = False  # the ideal coupling has no delay
    return _applicable(cmap, scenario.inputs(), params)


def _applicable(
    cmap: ConnectionMap, inputs: list[InputSignal], params: dict[str, dict[str, Any]]
) -> tuple[list[InputSignal], dict[str, dict[str, Any]]]:
    kept_inputs, kept_params = [], {}
    fed = {(c.target_fmu, c.target) for c in cmap.connections}
    for name, spec in cmap.fmus.items():
        if not spec.path.is_file():
            continue  # the master reports the missing FMU
        variables = {v.name: v for v in model_description(spec.path).modelVariables}
        for signal in inputs:
            var = variables.get(signal.variable)
            if (
                signal.fmu == name
                and var is not None
                and var.causality == "input"
                and (name, signal.variable) not in fed
                and signal.variable not in spec.inputs
            ):
                kept_inputs.append(signal)
        kept_params[name] = {
            k: v
            for k, v in params.get(name, {}).items()
            if k in variables and variables[k].causality == "parameter" and k not in spec.parameters
        }
    return kept_inputs, kept_params


def summarize(scenario: Scenario, result: Result, geometry: Geometry | None, decimation: int = 1) -> DriveRun:
    omega_ref = rpm_to_rad_per_s(float(scenario.speed.sample(np.array([scenario.stop_time]))[0]))
    figures = None
    if geometry is not None and decimation == 1:
        try:
            figures = figures_of_merit(result.of("plant"), geometry.electrical_period, omega_ref=omega_ref)
        except (ValueError, KeyError):
            figures = None  # too short, or no FMU named plant with our outputs
    switching = fallback = None
    if "controller" in result.signals and "duty[1]" in result.signals["controller"]:
        duties = np.column_stack([result.signals["controller"][f"duty[{p}]"] for p in (1, 2, 3)])
        if scenario.method in (1, 2):
            switching = switching_frequency(duties, scenario.step_size * decimation)
        strategy = result.signals["controller"].get("strategy")
        if strategy is not None and scenario.method == 4:
            fallback = float(np.mean(strategy[len(strategy) // 3 :] == 3))
    return DriveRun(scenario, result, geometry, figures, switching, fallback)


def run_title(run: DriveRun) -> str:
    """One line naming the run: method, speed, load, PWM, coupling."""
    s = run.scenario
    speed = (
        f"{s.speed.initial():g} rpm"
        if s.speed.is_constant
        else f"speed {s.speed.values[0]:g}..{s.speed.values[-1]:g} rpm (profile)"
    )
    load = (
        f"{s.load.initial():g} N.m"
        if s.load.is_constant
        else f"{s.load.values[0]:g}..{s.load.values[-1]:g} N.m (profile)"
    )
    held = ", held speed" if s.speed_mode == "held" else ""
    return f"{run.label} at {speed}, load {load}, {s.pwm} PWM, {run.result.coupling} coupling{held}"


def format_figures(run: DriveRun) -> str:
    f = run.figures
    head = run_title(run)
    if f is None:
        return head + ": too short for figures of merit (needs 4 electrical periods after settling)"
    lines = [
        head,
        f"  T_avg {f.T_avg:.3f} N.m  K_pk {f.K_pk:.1f} %  K_rms {f.K_rms:.2f} %  I_cu {f.I_cu:.4f} A  "
        f"peak current {f.i_peak:.2f} A  speed error {f.speed_error:+.2f} rpm  "
        f"({f.periods} electrical periods, {f.window * 1e3:.1f} ms)",
    ]
    if run.switching_hz is not None:
        lines.append(f"  mean switching frequency {run.switching_hz / 1e3:.2f} kHz per phase")
    if run.fallback_share is not None and run.fallback_share > 0:
        lines.append(f"  speed-limit fallback to PWM-DITC in {run.fallback_share * 100:.1f} % of the periods")
    return "\n".join(lines)


PLOT_KINDS = ("overview", "steady", "both")
PLOT_FILES = {"overview": "drive_overview.png", "steady": "drive.png"}


def default_plot(scenario: Scenario) -> str:
    """The steady detail for a constant operating point, the overview when something changes."""
    return "steady" if scenario.speed.is_constant and scenario.load.is_constant else "overview"


def plot_run(run: DriveRun, folder: Path, kind: str | None = None) -> list[Path]:
    """The run's figures in `folder` (PLOT_FILES): the overview of the whole run, the steady
    detail over two electrical periods of its figures-of-merit window, or both (kind None: the
    default for the scenario). Nothing when the run recorded no plant signals."""
    from .plots import plot_overview, plot_steady  # matplotlib is imported only when a figure is drawn

    if "plant" not in run.result.signals:
        return []
    kind = kind or default_plot(run.scenario)
    if kind not in PLOT_KINDS:
        raise ValueError(f"--plot: expected one of {', '.join(PLOT_KINDS)}, got '{kind}'")
    plant = run.result.of("plant")
    controller = run.result.of("controller") if "controller" in run.result.signals else None
    written = []
    if kind in ("overview", "both"):
        s = run.scenario
        load = s.load.sample(plant["time"]) if s.speed_mode == "free" else None
        written.append(
            plot_overview(
                folder / PLOT_FILES["overview"],
                plant,
                controller,
                title=run_title(run),
                speed_ref_rpm=s.speed.sample(plant["time"]),
                load=load,
            )
        )
    if kind in ("steady", "both"):
        window = slice(None)
        if run.geometry is not None:
            period = run.geometry.electrical_period
            try:
                window = plot_window(plant["theta"], steady_window(plant["theta"], period), period)
            except ValueError:
                window = slice(None)  # too short for a steady window: the whole run
        written.append(
            plot_steady(folder / PLOT_FILES["steady"], plant, controller, title=run_title(run), window=window)
        )
    return written
