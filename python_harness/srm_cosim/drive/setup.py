"""What a drive run was set up with, as its FMUs got it: which FMU plays which role, each one's
model and file, the parameters it started with and where each of its inputs came from. The run's
summary (summary.py) reads this to say what ran, not what the command line asked for."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.model_description import ModelDescription

from srm_cosim.cosim.connections import ROLES, ConnectionMap
from srm_cosim.cosim.master import InputSignal
from srm_cosim.cosim.results import Result
from srm_cosim.drive.scenario import Scenario
from srm_cosim.fmi.fmu import coerce
from srm_cosim.machine.speed import rpm_to_rad_per_s


@dataclass(frozen=True)
class InputSource:
    """Where an input's value came from: "scenario", "map" (a constant of [fmus.X.inputs]),
    "connection" (another FMU's output, `source`) or "start" (nothing: its start value)."""

    kind: str
    value: float | None = None
    source: str = ""


@dataclass(frozen=True)
class FmuInfo:
    name: str  # in the map
    model: str  # the model description's modelName
    path: Path
    parameters: Mapping[str, Any]  # at the start of the run: start value, then the map's, the scenario's, --set
    inputs: Mapping[str, InputSource]
    outputs: frozenset[str]
    origin: str | None = None  # where it comes from, when `path` is an extraction (an SSP's member)

    def parameter(self, name: str) -> Any | None:
        return self.parameters.get(name)

    def feed(self, name: str) -> InputSource | None:
        """Where the input `name` came from; None when the FMU has no such input."""
        return self.inputs.get(name)

    def driven_by_scenario(self, name: str) -> bool:
        feed = self.feed(name)
        return feed is not None and feed.kind == "scenario"


@dataclass(frozen=True)
class DriveSetup:
    roles: Mapping[str, str] = field(default_factory=dict)  # role -> FMU name, for the roles the map has
    fmus: Mapping[str, FmuInfo] = field(default_factory=dict)

    def fmu(self, role: str) -> FmuInfo | None:
        name = self.roles.get(role)
        return None if name is None else self.fmus.get(name)

    def role_of(self, name: str) -> str | None:
        return next((role for role, fmu in self.roles.items() if fmu == name), None)

    def who(self, role: str) -> str:
        """ "the plant (motor, SRMPlant)": a role with its FMU's map and model names."""
        info = self.fmu(role)
        if info is None:
            return f"the {role} ({self.roles.get(role, 'none')})"
        return f"the {role} ({info.name}, {info.model})"


def _start_values(md: ModelDescription) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for v in md.modelVariables:
        if v.causality == "parameter" and v.start is not None:
            try:
                values[v.name] = coerce(v, v.start)
            except ValueError:
                values[v.name] = v.start  # a start value the FMU itself must judge
    return values


def describe_setup(
    cmap: ConnectionMap,
    descriptions: Mapping[str, ModelDescription],
    inputs: Sequence[InputSignal],
    overrides: Mapping[str, Mapping[str, Any]],
) -> DriveSetup:
    """The setup of a run on cmap: descriptions per FMU name (Master.descriptions), the scenario
    inputs the master applies and the parameters it sets over the map's (the `overrides` of
    Master: the scenario's where they apply, and --set)."""
    roles = {role: name for role in ROLES if (name := cmap.fmu_of(role)) is not None}
    fed = {(c.target_fmu, c.target): f"{c.source_fmu}.{c.source}" for c in cmap.connections}
    driven = {(s.fmu, s.variable) for s in inputs}
    fmus = {}
    for name, spec in cmap.fmus.items():
        md = descriptions[name]
        feeds = {}
        for v in md.modelVariables:
            if v.causality != "input":
                continue
            if (name, v.name) in fed:
                feeds[v.name] = InputSource("connection", source=fed[(name, v.name)])
            elif v.name in overrides.get(name, {}):  # --set wins over the map (Master's order)
                feeds[v.name] = InputSource("map", value=float(overrides[name][v.name]))
            elif v.name in spec.inputs:
                feeds[v.name] = InputSource("map", value=float(spec.inputs[v.name]))
            elif (name, v.name) in driven:
                feeds[v.name] = InputSource("scenario")
            else:
                feeds[v.name] = InputSource("start")
        fmus[name] = FmuInfo(
            name=name,
            model=md.modelName,
            path=spec.path,
            parameters={**_start_values(md), **spec.parameters, **overrides.get(name, {})},
            inputs=feeds,
            outputs=frozenset(v.name for v in md.modelVariables if v.causality == "output"),
            origin=spec.origin,
        )
    return DriveSetup(roles, fmus)


def assumed_setup(
    result: Result, parameters: Mapping[str, Mapping[str, Any]], driven: Sequence[InputSignal]
) -> DriveSetup:
    """A setup for a Result recorded without one (summarize called on its own): the FMUs named
    plant and controller in their roles, with the parameters and inputs the scenario meant to
    give them; what the FMUs themselves declare is unknown."""
    roles = {role: role for role in ROLES if role in result.signals}
    fmus = {}
    for name in result.signals:
        feeds = {s.variable: InputSource("scenario") for s in driven if s.fmu == name}
        fmus[name] = FmuInfo(
            name, "?", Path("?"), dict(parameters.get(name, {})), feeds, frozenset(result.signals[name])
        )
    return DriveSetup(roles, fmus)


def reference_speed(scenario: Scenario, setup: DriveSetup, t: float) -> float | None:
    """The speed reference at t [rad/s] a run's speed error is taken against: the scenario's where
    it reached the speed loop (the controller's omega_ref, not in torque control) or the held
    plant (its omega_set), the map's constant omega_set when that holds the speed; None when
    nothing of the run follows a speed reference (torque control at free speed, say)."""
    plant, controller = setup.fmu("plant"), setup.fmu("controller")
    held = plant is not None and plant.parameter("speed_mode") == 1
    loop = controller is not None and controller.driven_by_scenario("omega_ref")
    if loop and controller is not None and controller.parameter("control_mode") not in (None, 0):
        loop = False
    if loop or (held and plant is not None and plant.driven_by_scenario("omega_set")):
        return rpm_to_rad_per_s(float(scenario.speed.sample(np.array([t]))[0]))
    feed = plant.feed("omega_set") if plant is not None else None
    if held and feed is not None and feed.kind == "map":
        return feed.value
    reference = controller.feed("omega_ref") if controller is not None else None
    speed_loop = controller is not None and controller.parameter("control_mode") in (None, 0)
    if speed_loop and reference is not None and reference.kind == "map":  # an SSP's or a map's constant
        return reference.value
    return None
