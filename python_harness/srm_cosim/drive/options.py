"""The command's option values, checked before anything runs: numbers that must be positive,
methods by name, and `--set FMU.VAR=VALUE` against the FMUs' model descriptions. Every fault
is one message that names the option, the value given and what is expected."""

from __future__ import annotations

import argparse
import difflib
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from fmpy.model_description import ModelDescription

from srm_cosim.cosim.connections import ConnectionMap, MapError
from srm_cosim.drive.scenario import METHODS
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import coerce

SETTABLE = ("parameter", "input")


def positive(unit: str, integer: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number > 0 (a whole one if integer); unit for the message."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number of {unit} > 0, got '{text}'") from None
        if not (math.isfinite(value) and value > 0) or (integer and not value.is_integer()):
            kind = "a whole number" if integer else "a number"
            raise argparse.ArgumentTypeError(f"expected {kind} of {unit} > 0, got '{text}'")
        return int(value) if integer else value

    parse.__name__ = f"positive {unit}"  # argparse names the type in its messages
    return parse


def window_span(text: str) -> tuple[float, float]:
    """An argparse type: `T0:T1` in seconds, finite, 0 <= T0 < T1 (check_window takes the rest)."""
    first, colon, last = text.partition(":")
    try:
        t0, t1 = float(first), float(last)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T0:T1 in seconds, e.g. 0.1:0.3, got '{text}'") from None
    if not colon or not (math.isfinite(t0) and math.isfinite(t1)):
        raise argparse.ArgumentTypeError(f"expected T0:T1 in seconds, e.g. 0.1:0.3, got '{text}'")
    if not 0 <= t0 < t1:
        raise argparse.ArgumentTypeError(f"expected 0 <= T0 < T1, got '{text}'")
    return t0, t1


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


def add_engine_options(p: argparse.ArgumentParser, serial_default: bool) -> None:
    """Where the runs go: this process, a local Dask cluster, or a running one."""
    p.add_argument(
        "--workers",
        type=positive("worker processes", integer=True),
        default=None,
        help="a local Dask cluster of this many single-threaded worker processes"
        + (" (default: one per core)" if not serial_default else " (default: the runs one after the other here)"),
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786"
        + (" (default: DASK_SCHEDULER_ADDRESS, else a local cluster)" if not serial_default else ""),
    )
    if not serial_default:
        p.add_argument("--serial", action="store_true", help="run the points one after the other here, no Dask")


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
