"""The drive's option rules, checked before anything runs: methods by name, `--set FMU.VAR=VALUE`
against the FMUs' model descriptions, a figures window within the run, an option that the map
sets too, a method asked of a controller that has none, the run length when none is given. Every
fault is one message that names the option, the value given and what is expected."""

from __future__ import annotations

import argparse
import difflib
from collections.abc import Mapping, Sequence
from typing import Any

from fmpy.model_description import ModelDescription

from srm_cosim.cosim.connections import ConnectionMap, MapError
from srm_cosim.drive.run import machine_geometry, run_length
from srm_cosim.drive.scenario import METHOD_NAMES, METHODS
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import coerce

SETTABLE = ("parameter", "input")


def check_window(window: tuple[float, float], stop_time: float, decimation: int) -> None:
    """--window within the run, whose every step is recorded (the figures need each one)."""
    t0, t1 = window
    given = f"--window {t0:g}:{t1:g}"
    if t1 > stop_time * (1 + 1e-9):
        raise UserError(f"{given}: ends after the run's stop time, {stop_time:g} s")
    if decimation != 1:
        raise UserError(f"{given}: the figures need every step recorded, not one in {decimation} (--decimation)")


def method_number(text: str) -> int:
    key = text.lower()
    if key in METHODS:
        return METHODS[key]
    if key.isdigit() and int(key) in METHODS.values():
        return int(key)
    raise argparse.ArgumentTypeError(f"unknown method '{text}': expected one of {', '.join(METHODS)} or 1..4")


def parse_value(text: str) -> int | float | bool | str:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def parse_sets(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """--set FMU.VAR=VALUE, repeatable; the names are checked by check_sets."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, equals, value = item.partition("=")
        fmu, dot, var = key.partition(".")
        if not (equals and dot and fmu and var):
            raise MapError(f"--set {item}: expected <fmu>.<variable>=<value>, e.g. plant.U_dc=300")
        out.setdefault(fmu, {})[var] = parse_value(value)
    return out


def check_sets(
    sets: Mapping[str, Mapping[str, Any]], descriptions: Mapping[str, ModelDescription], option: str = "--set"
) -> None:
    """Every --set names an FMU of the run, a parameter or input of it, and a value of its type;
    option: how the messages name where the value came from (a sweep spec's entry)."""
    for fmu, values in sets.items():
        if fmu not in descriptions:
            raise MapError(
                f"{option} {fmu}.{next(iter(values))}: no FMU named '{fmu}' in this run "
                f"(FMUs: {', '.join(sorted(descriptions))})"
            )
        md = descriptions[fmu]
        variables = {v.name: v for v in md.modelVariables}
        for name, value in values.items():
            given = f"{option} {fmu}.{name}={value}"
            var = variables.get(name)
            if var is None:
                near = difflib.get_close_matches(name, [v for v in variables if variables[v].causality in SETTABLE])
                hint = f"; did you mean {' or '.join(near)}?" if near else ""
                raise MapError(f"{given}: {fmu} ({md.modelName}) has no variable '{name}'{hint}")
            if var.causality not in SETTABLE:
                raise MapError(
                    f"{given}: '{name}' is an {var.causality} of {fmu}; only parameters and inputs can be set"
                )
            try:
                coerce(var, value, fmu)
            except ValueError as exc:
                raise MapError(f"{option} {exc}") from None


# What each scenario option sets on the FMUs of the roles: a map that sets the same itself would
# silently win over the option (or half of it: --speed also sets the plant's start speed).
OPTION_TARGETS = {
    "method": (("controller", "method"),),
    "speed": (("controller", "omega_ref"), ("plant", "omega_set"), ("plant", "omega_0")),
    "load": (("plant", "T_load"), ("controller", "T_ref_in"), ("controller", "T_ref_0")),
    "pwm": (("plant", "pwm_mode"),),
    "speed_mode": (("plant", "speed_mode"),),
    "control_mode": (("controller", "control_mode"),),
}


def check_map_conflicts(cmap: ConnectionMap, given: set[str]) -> None:
    """An option given on the command line that the map sets too is refused, naming the entry."""
    for option in sorted(given & set(OPTION_TARGETS)):
        for role, variable in OPTION_TARGETS[option]:
            fmu = cmap.fmu_of(role)
            spec = cmap.fmus.get(fmu) if fmu else None
            for section, values in (("parameters", spec.parameters), ("inputs", spec.inputs)) if spec else ():
                if variable in values:
                    raise MapError(
                        f"--{option.replace('_', '-')}: the map sets {fmu}.{variable} = {values[variable]} "
                        f"([fmus.{fmu}.{section}]); give it in one place, the option or the map"
                    )


def _has_parameter(md: ModelDescription, name: str) -> bool:
    return any(v.name == name and v.causality == "parameter" for v in md.modelVariables)


def check_method(method: int | None, cmap: ConnectionMap, descriptions: Mapping[str, ModelDescription]) -> None:
    """A method (--method) is selected on the controller role's 'method' parameter: refused, naming
    what is missing, when the map has no controller role or its controller no such parameter."""
    if method is None:
        return
    given = f"--method {METHOD_NAMES[method].lower()}"
    name = cmap.fmu_of("controller")
    controller = descriptions.get(name) if name is not None else None
    if controller is None:
        raise MapError(f'{given}: no controller role in the map to select it on ([roles] controller = "<FMU>")')
    if not _has_parameter(controller, "method"):
        raise MapError(f"{given}: the controller ({controller.modelName}) has no 'method' parameter to select")


def stop_time_for(cmap: ConnectionMap, speed_rpm: float, step: float) -> float:
    """The run length when --stop-time is not given: 12 electrical periods at the initial speed, from
    the machine data the map's FMUs ship (refused when none does)."""
    geometry = machine_geometry(cmap)
    if geometry is None:
        raise MapError(
            "--stop-time: none of the FMUs ships machine data to derive the run length from; give "
            "--stop-time in seconds"
        )
    return run_length(speed_rpm, geometry, step)
