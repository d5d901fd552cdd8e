"""Runs one scenario of the drive through the master and computes its figures of merit:
the function behind `srm-cosim run`, importable for scripted sweeps."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.cosim.connections import ConnectionMap, MapError
from srm_cosim.cosim.isolate import run_isolated
from srm_cosim.cosim.master import InputSignal, Master, Session
from srm_cosim.cosim.results import Result
from srm_cosim.drive.metrics import (
    EXACT_SIGNALS,
    EXACT_TORQUE,
    PHASE_CURRENTS,
    SETTLE_FRACTION,
    Figures,
    figures_of_merit,
    rotor_angle,
    steady_window,
    switching_frequency,
    time_span,
    time_window,
)
from srm_cosim.drive.presets import apply_preset, preset_named
from srm_cosim.drive.progress import step_bar
from srm_cosim.drive.scenario import METHOD_NAMES, Scenario, default_map
from srm_cosim.drive.setup import DriveSetup, assumed_setup, describe_setup, reference_speed
from srm_cosim.errors import SrmCosimError, UserError
from srm_cosim.fmi.fmu import model_description
from srm_cosim.machine.geometry import Geometry, default_stop_time

SLOWEST_RPM_FOR_RUN_LENGTH = 50.0  # below this the default run length stops growing


class WindowError(UserError):
    """A figures window (`--window T0:T1`) that cannot be used: too few periods, or steps not all
    recorded. `reason` is the message without the window."""

    def __init__(self, window: tuple[float, float], reason: str):
        super().__init__(f"window {window[0]:g}:{window[1]:g}: {reason}")
        self.reason = reason


class NoFigures(SrmCosimError):
    """Why a run has no figures of merit; the message is what `srm-cosim run` prints instead."""


@dataclass
class DriveRun:
    scenario: Scenario
    result: Result
    geometry: Geometry | None
    figures: Figures | None
    switching_hz: float | None
    fallback_share: float | None  # share of periods DPTC spent in its PWM-DITC fallback
    setup: DriveSetup = field(default_factory=DriveSetup)
    figures_note: str | None = None  # why there are no figures, when there are none
    window: slice | None = None  # the steps the figures cover
    window_asked: tuple[float, float] | None = None  # [T0, T1] s of --window; None: the steady window
    speed_reference: float | None = None  # rad/s, the one the figures' speed error is taken against

    @property
    def method(self) -> int | None:
        """The torque-control method the controller ran, None for a controller without `method`."""
        controller = self.setup.fmu("controller")
        value = controller.parameter("method") if controller is not None else None
        return int(value) if value is not None else None

    @property
    def label(self) -> str:
        """The method (our controller), else the controller's model name: a swapped-in controller
        is not "DPTC"."""
        method = self.method
        if method is not None:
            return METHOD_NAMES.get(method, f"method {method}")
        controller = self.setup.fmu("controller")
        return controller.model if controller is not None else "no controller role"

    def signals_of(self, role: str) -> dict[str, np.ndarray] | None:
        """The recorded signals (with time) of the FMU in a role; None without one."""
        name = self.setup.roles.get(role)
        return self.result.of(name) if name is not None and name in self.result.signals else None


def machine_geometry(cmap: ConnectionMap) -> Geometry | None:
    """The geometry of the first machine data shipped by the map's FMUs, the plant role's first."""
    plant = cmap.fmu_of("plant")
    names = sorted(cmap.fmus, key=lambda name: name != plant)
    for name in names:
        path = cmap.fmus[name].path
        geometry = Geometry.of_fmu(path) if path.is_file() else None
        if geometry is not None:
            return geometry
    return None


def run_length(speed_rpm: float, geometry: Geometry, step: float = 1e-4) -> float:
    """The default stop time of a run at a speed: 12 electrical periods, at least 0.2 s."""
    return default_stop_time(geometry.period_time(max(abs(speed_rpm), SLOWEST_RPM_FOR_RUN_LENGTH)), step=step)


def with_run_length(scenario: Scenario, cmap: ConnectionMap) -> Scenario:
    """The scenario with its stop time: as given, else `srm-cosim run`'s rule (run_length) from the
    machine data the map's FMUs ship; a UserError when none ships any."""
    if scenario.stop_time is not None:
        return scenario
    geometry = machine_geometry(cmap)
    if geometry is None:
        raise UserError(
            "stop_time: none of the FMUs ships machine data to derive the run length from; give Scenario(stop_time=...)"
        )
    return replace(scenario, stop_time=run_length(scenario.speed.initial(), geometry, scenario.step_size))


def with_preset(cmap: ConnectionMap, preset: str | None) -> ConnectionMap:
    """The map with its preset applied: `preset` if given, else the map's own (if any)."""
    if preset is not None:
        cmap = replace(cmap, preset=preset)
    if cmap.preset is None:
        return cmap
    return apply_preset(cmap, preset_named(cmap.preset, "preset"))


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
    window: tuple[float, float] | None = None,
    kernel: str | None = None,
    session: Session | None = None,
    isolate: bool = False,
    preset: str | None = None,
) -> DriveRun:
    """Couples plant and controller (the default map, or cmap) and runs the scenario.

    The scenario goes to the FMUs of the map's roles (ConnectionMap.fmu_of): its speed and load
    to the plant's and controller's inputs, its settings to their parameters.
    overrides: extra parameters per FMU name, applied over the scenario's ("--set").
    record: per FMU name, the outputs to record (default: every output).
    allow_unit_mismatch: see Master ("--allow-unit-mismatch").
    apply_scenario: False when the map carries every parameter and input value itself (an SSP:
    `srm-cosim run --ssp`); the scenario then gives only the run length, step and figures.
    window: [T0, T1] s: the figures over the whole electrical periods inside it ("--window")
    instead of the steady window; WindowError when it holds too few.
    kernel: what steps the run, "native", "python" or None (native when available; see Master).
    session: a Session whose FMU instances the run reuses (reset, not instantiated again): for a
    sweep of many runs over the same FMUs, see master.Session.
    preset: a drive preset (drive/presets.py, "bench") over the map's own; beneath its parameters."""
    if cmap is None:
        cmap = default_map(**{k: v for k, v in (("plant", plant), ("controller", controller)) if v is not None})
    cmap = with_preset(cmap, preset)
    scenario = with_run_length(scenario, cmap)
    inputs, params = _run_settings(cmap, scenario, coupling, apply_scenario, overrides or {})
    master = Master(
        cmap,
        coupling=coupling,
        step_size=scenario.step_size,
        inputs=inputs,
        overrides=params,
        decimation=decimation,
        progress=step_bar(progress),
        record=record,
        allow_unit_mismatch=allow_unit_mismatch,
        kernel=kernel,
    )
    setup = describe_setup(cmap, master.descriptions, inputs, params)
    if isolate:  # the FMU calls in a child process: a crash keeps what was recorded (isolate.py)
        if session is not None:
            raise UserError("isolate: the FMUs run in a child process, so instances cannot be kept in a session")
        result = run_isolated(master, scenario.length)
    else:
        result = master.run(scenario.length, session=session)
    return summarize(scenario, result, machine_geometry(cmap), decimation, setup=setup, window=window)


def _run_settings(
    cmap: ConnectionMap,
    scenario: Scenario,
    coupling: str | None,
    apply_scenario: bool,
    overrides: Mapping[str, Mapping[str, Any]],
) -> tuple[list[InputSignal], dict[str, dict[str, Any]]]:
    """The inputs and parameters of a run: the scenario's (or, when the map carries them itself,
    only the ideal coupling's switch), then the overrides over them."""
    if apply_scenario:
        inputs, params = scenario_settings(cmap, scenario, coupling)
    else:  # only the ideal coupling's switch, where the map leaves it to us
        controller_fmu = cmap.fmu_of("controller")
        ideal = {controller_fmu: {"delay_compensation": False}} if coupling == "gauss-seidel" and controller_fmu else {}
        inputs, params = _applicable(cmap, [], ideal)
    check_overrides(cmap, inputs, overrides)
    for name, extra in overrides.items():
        params.setdefault(name, {}).update(extra)
    return inputs, {name: values for name, values in params.items() if name in cmap.fmus}


def check_overrides(
    cmap: ConnectionMap,
    inputs: Sequence[InputSignal],
    overrides: Mapping[str, Mapping[str, Any]],
    option: str = "--set",
) -> None:
    """No override sets an input that a connection feeds or the scenario drives (MapError naming
    it, as `option`): the value would be overwritten at the first step."""
    driven = {(s.fmu, s.variable) for s in inputs}
    fed = {(c.target_fmu, c.target): f"{c.source_fmu}.{c.source}" for c in cmap.connections}
    for name, extra in overrides.items():
        for variable in extra:
            if (name, variable) in fed:
                raise MapError(
                    f"{option} {name}.{variable}: this input is fed by {fed[(name, variable)]} (a connection "
                    "of the map), so a value set here would be overwritten at the first step"
                )
            if (name, variable) in driven:
                raise MapError(
                    f"{option} {name}.{variable}: this input follows the scenario's speed or load; give it "
                    "with --speed or --load instead"
                )


def scenario_settings(
    cmap: ConnectionMap, scenario: Scenario, coupling: str | None = None
) -> tuple[list[InputSignal], dict[str, dict[str, Any]]]:
    """What the scenario sets on the map's FMUs: its input signals and its parameters per FMU.

    Each FMU takes the scenario's signals and settings only where it has them (a swapped-in
    controller may have no `method`), and not where the map itself connects an input or gives
    the value. Returns (inputs, parameters per FMU name)."""
    plant_fmu, controller_fmu = cmap.fmu_of("plant"), cmap.fmu_of("controller")
    params: dict[str, dict[str, Any]] = {}
    if plant_fmu is not None:
        params[plant_fmu] = scenario.plant_parameters()
    if controller_fmu is not None:
        params[controller_fmu] = scenario.controller_parameters()
        if coupling == "gauss-seidel":
            params[controller_fmu]["delay_compensation"] = False  # the ideal coupling has no delay
    return _applicable(cmap, scenario.inputs(plant_fmu, controller_fmu), params)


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


def summarize(
    scenario: Scenario,
    result: Result,
    geometry: Geometry | None,
    decimation: int = 1,
    *,
    setup: DriveSetup | None = None,
    window: tuple[float, float] | None = None,
    kernel: str | None = None,
    session: Session | None = None,
) -> DriveRun:
    """The figures of merit and the rest of a run's summary, from the FMUs of its roles.

    setup: what the run was set up with (describe_setup); without it the FMUs named plant and
    controller, as the scenario meant to set them. window: see run_drive."""
    if setup is None:
        parameters = {"plant": scenario.plant_parameters(), "controller": scenario.controller_parameters()}
        setup = assumed_setup(result, parameters, scenario.inputs())
    run = DriveRun(scenario, result, geometry, None, None, None, setup, window_asked=window)
    try:
        run.window, run.figures, run.speed_reference = _figures(run, decimation)
    except NoFigures as exc:
        run.figures_note = str(exc)
    controller = run.signals_of("controller")
    method = run.method
    if controller is not None and all(f"duty[{p}]" in controller for p in (1, 2, 3)):
        # over the whole run and its last two thirds, as the table has always had them; over the
        # figures' window when one was asked for
        span = run.window if window is not None and run.window is not None else slice(None)
        duties = np.column_stack([controller[f"duty[{p}]"] for p in (1, 2, 3)])[span]
        if method in (1, 2):
            run.switching_hz = switching_frequency(duties, scenario.step_size * decimation)
        strategy = controller.get("strategy")
        if strategy is not None and method == 4:
            kept = strategy[span] if window is not None else strategy[len(strategy) // 3 :]
            run.fallback_share = float(np.mean(kept == 3))
    return run


def _figures(run: DriveRun, decimation: int) -> tuple[slice, Figures, float | None]:
    """The figures of the plant role's signals, their window and speed reference; NoFigures says
    why there are none, WindowError that the window asked for cannot be used. A plant without the
    exact step statistics gets the figures its signals allow, sampled; the run's notes say so."""
    setup, asked = run.setup, run.window_asked
    plant = _plant_signals(run)
    if run.geometry is None:
        raise NoFigures(
            "figures of merit: no FMU of the map ships machine data (resources/machine_data.txt): "
            "the electrical period is unknown"
        )
    period = run.geometry.electrical_period
    if decimation != 1:
        if asked is not None:
            raise WindowError(asked, "the figures need every step recorded (decimation 1)")
        raise NoFigures(
            f"figures of merit: they need every step recorded; this run kept one in {decimation} (decimation)"
        )
    angle, _basis = rotor_angle(plant)
    if asked is None:
        try:
            window = (
                steady_window(angle, period)
                if angle is not None
                else time_span(plant["time"], SETTLE_FRACTION * run.scenario.length, run.scenario.length)
            )
        except ValueError as exc:
            raise NoFigures(f"figures of merit: {exc}") from None
        t_reference = run.scenario.length
    else:
        t0, t1 = asked
        try:
            window = (
                time_window(plant["time"], angle, period, t0, t1)
                if angle is not None
                else time_span(plant["time"], t0, t1)
            )
        except ValueError as exc:
            raise WindowError(asked, str(exc)) from None
        t_reference = t1
    omega_ref = reference_speed(run.scenario, setup, t_reference)
    try:
        figures = figures_of_merit(plant, period, omega_ref=omega_ref, window=window)
    except ValueError as exc:
        raise NoFigures(f"figures of merit: {exc}") from None
    run.result.notes.extend(figures_notes(run, figures))
    return window, figures, omega_ref


def _plant_signals(run: DriveRun) -> dict[str, np.ndarray]:
    """The plant role's recorded signals; NoFigures when there is none, or it recorded nothing a
    figure is computed from (no torque, no phase current)."""
    setup = run.setup
    plant_name = setup.roles.get("plant")
    if plant_name is None:
        names = ", ".join(sorted(setup.fmus or run.result.signals))
        raise NoFigures(f'figures of merit: no plant role in the map ([roles] plant = "<FMU>"; FMUs: {names})')
    plant = run.signals_of("plant")
    if plant is None:
        raise NoFigures(f"figures of merit: {setup.who('plant')} recorded no signals")
    torque = "T_e" in plant or all(name in plant for name in EXACT_TORQUE)
    if not torque and not any(name in plant for name in (*PHASE_CURRENTS, "i_sq_mean")):
        wanted = [name for name in ("theta", "omega", "T_e", *PHASE_CURRENTS) if name not in plant]
        exact = [name for name in EXACT_SIGNALS if name not in plant]
        raise NoFigures(
            f"figures of merit: {setup.who('plant')} {_lacks(run, wanted)} "
            f"(nor the step statistics {_quoted(exact)}): no figure can be computed"
        )
    return plant


def _quoted(names: Sequence[str]) -> str:
    return ", ".join(f"'{name}'" for name in names)


def _lacks(run: DriveRun, names: Sequence[str]) -> str:
    """ "has no outputs 'a', 'b'" or, for outputs the plant has but the run left out, "did not record 'a'"."""
    info = run.setup.fmu("plant")
    absent = [n for n in names if info is None or n not in info.outputs]
    unrecorded = [n for n in names if n not in absent]
    parts = [f"has no output{'s' if len(absent) > 1 else ''} {_quoted(absent)}"] if absent else []
    parts += [f"did not record {_quoted(unrecorded)}"] if unrecorded else []
    return " and ".join(parts)


def figures_notes(run: DriveRun, figures: Figures) -> list[str]:
    """The run's notes on figures that are sampled, absent, or over a window not found from theta."""
    who = run.setup.who("plant")
    plant = run.signals_of("plant") or {}
    notes = []
    if figures.sampled:
        lacking = [name for name in EXACT_SIGNALS if name not in plant]
        at = f" ({1e-3 / run.result.step_size:g} kHz)" if run.result.step_size > 0 else ""
        verb = "is" if len(figures.sampled) == 1 else "are"
        notes.append(
            f"figures of merit: {', '.join(figures.sampled)} {verb} sampled, from the values at the communication "
            f"points{at}: {who} {_lacks(run, lacking)} (the exact per-step statistics)"
            + ("; a torque peak between two points is missed" if "K_pk" in figures.sampled else "")
        )
    for what, signals in figures.absent:
        notes.append(f"figures of merit: no {what}: {who} {_lacks(run, signals)}")
    if figures.basis == "omega":
        notes.append(
            f"figures of merit: {who} {_lacks(run, ['theta'])}: the window's electrical periods are counted on the "
            "integral of omega"
        )
    elif figures.basis == "time":
        span = "--window's span" if run.window_asked else f"the last {(1 - SETTLE_FRACTION) * 100:g} % of the run"
        notes.append(
            f"figures of merit: {who} {_lacks(run, ['theta', 'omega'])}: no rotor angle, so the window is {span} "
            "in time, not whole electrical periods"
        )
    return notes
