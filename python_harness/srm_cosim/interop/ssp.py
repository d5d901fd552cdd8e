"""SSP 1.0 both ways, the package's SSP interface: the drive as an .ssp (a parameter set per method
and table speed), and an .ssp read back into a ConnectionMap with its start values and the
scenario they describe (docs/interop.md). The archive itself is written by ssp_write and read by
ssp_read; their shared names are in ssp_format."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.cosim.connections import ConnectionMap
from srm_cosim.drive.operating_point import LOAD, table_scenario
from srm_cosim.drive.run import machine_geometry, run_length, scenario_settings
from srm_cosim.drive.scenario import METHODS, Profile, Scenario
from srm_cosim.interop.ssp_format import ParameterSet, SspError, SspSystem
from srm_cosim.interop.ssp_read import read_ssp
from srm_cosim.interop.ssp_write import export_ssp
from srm_cosim.machine.speed import RAD_PER_S_PER_RPM

METHOD_KEYS = {number: key for key, number in METHODS.items()}

# the package's SSP interface: what callers import from here
__all__ = [
    "BOUND_RPM",
    "ParameterSet",
    "SspError",
    "SspSystem",
    "export_drive_ssp",
    "export_ssp",
    "read_ssp",
    "scenario_of",
    "start_values",
    "table_sets",
]


def set_name(method: int, speed_rpm: float) -> str:
    """The name of a table operating point's set, as the reference cases name it: dptc_400rpm."""
    return f"{METHOD_KEYS[method]}_{speed_rpm:g}rpm"


def start_values(cmap: ConnectionMap, scenario: Scenario) -> dict[str, dict[str, Any]]:
    """Per FMU, every value `run_drive` would set for the scenario: the map's parameters and
    constant inputs, the scenario's parameters and its inputs (which must be constant: SSP 1.0
    has start values, not signals of time)."""

    inputs, params = scenario_settings(cmap, scenario)
    values = {name: {**spec.parameters, **params.get(name, {}), **spec.inputs} for name, spec in cmap.fmus.items()}
    for signal in inputs:
        if np.ndim(signal.values) != 0:
            raise SspError(
                f"scenario input {signal.fmu}.{signal.variable}: a profile cannot be an SSP start value; "
                "export constant operating points"
            )
        values[signal.fmu][signal.variable] = float(signal.values)
    return values


def table_sets(
    cmap: ConnectionMap, methods: Sequence[int] = (1, 2, 3, 4), speeds: Sequence[float] = (200.0, 400.0, 800.0)
) -> list[ParameterSet]:
    """One set per method and operating point of the paper's table (5 N.m)."""

    sets = []
    for method in methods:
        for rpm in speeds:
            scenario = table_scenario(method, rpm, stop_time=1.0)
            sets.append(
                ParameterSet(
                    set_name(method, rpm),
                    start_values(cmap, scenario),
                    f"{METHOD_KEYS[method].upper()} at {rpm:g} rpm and {LOAD:g} N.m, from the operating point",
                )
            )
    return sets


# ---------------------------------------------------------------------------------- the drive
BOUND_RPM = 400.0  # the operating point the SSD binds: what `srm-cosim run` runs by default


def export_drive_ssp(
    path: str | Path, cmap: ConnectionMap, methods: Sequence[int] = (4, 1, 2, 3)
) -> tuple[Path, list[ParameterSet]]:
    """The drive as an .ssp: a set per method (in the order given) and table speed; the SSD binds
    the first method at 400 rpm, and its default experiment is that set's run length (12
    electrical periods, at least 0.2 s). Returns the file and the sets, the bound one first."""

    methods = list(dict.fromkeys(methods))
    sets = table_sets(cmap, methods)
    bound = set_name(methods[0], BOUND_RPM)
    sets.sort(key=lambda s: s.name != bound)
    step = cmap.step_size or 1e-4
    geometry = machine_geometry(cmap)
    if geometry is None:
        raise SspError(f"{cmap.origin}: none of the FMUs ships machine data to derive the run length from")
    stop = run_length(BOUND_RPM, geometry, step)
    return export_ssp(path, cmap, sets, bound=bound, stop_time=stop, step_size=step), sets


def scenario_of(system: SspSystem, stop_time: float | None = None) -> Scenario:
    """The scenario an SSP's start values describe, for the run length, the step and the figures
    of merit (the values themselves reach the FMUs through the map)."""

    stop = stop_time or system.stop_time
    if stop is None:
        raise SspError(f"{system.cmap.origin}: the SSP has no DefaultExperiment stopTime; give --stop-time")
    if system.start_time != 0.0:
        raise SspError(f"{system.cmap.origin}: DefaultExperiment startTime {system.start_time:g} s: runs start at 0")
    plant = system.values.get("plant", {})
    controller = system.values.get("controller", {})
    return Scenario(
        method=int(controller.get("method", 4)),
        speed=Profile.constant(float(controller.get("omega_ref", 0.0)) / RAD_PER_S_PER_RPM),
        load=Profile.constant(float(plant.get("T_load", 0.0))),
        stop_time=stop,
        step_size=system.step_size or 1e-4,
        speed_mode="held" if plant.get("speed_mode") == 1 else "free",
        control_mode="torque" if controller.get("control_mode") == 1 else "speed",
        pwm="average" if plant.get("pwm_mode") == 0 else "carrier",
        start_at_operating_point=False,
    )
