"""What the values of a sweep spec mean: the scenario fields a spec may set or sweep (and how
each value becomes the field's), an axis's forms (a list, a range, a log range) and TOML's
dotted keys, flattened to the spec's names ("plant.R"). Every fault is a SpecError."""

from __future__ import annotations

import argparse
import difflib
import math
from collections.abc import Callable, Mapping
from typing import Any

from srm_cosim.cosim.connections import MapError
from srm_cosim.drive.options import method_number
from srm_cosim.drive.scenario import Profile, ProfileError

RANGE_KEYS = {"from", "to", "num", "step", "log"}


class SpecError(MapError):
    """A sweep spec that cannot run; the message names the file and the entry."""


# ------------------------------------------------------------------------------ scenario fields
def _choice(*options: str) -> Callable[[Any, str], str]:
    def parse(value: Any, where: str) -> str:
        if value not in options:
            raise SpecError(f"{where}: expected one of {', '.join(options)}, got {value!r}")
        return str(value)

    return parse


def _number(low: float, strict: bool, unit: str) -> Callable[[Any, str], float]:
    def parse(value: Any, where: str) -> float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        if not ok or (value <= low if strict else value < low):
            raise SpecError(f"{where}: expected a number of {unit} {'>' if strict else '>='} {low:g}, got {value!r}")
        return float(value)

    return parse


def _method(value: Any, where: str) -> int:
    try:
        return method_number(str(value))
    except argparse.ArgumentTypeError as exc:
        raise SpecError(f"{where}: {exc}") from None


def _profile(what: str, unit: str) -> Callable[[Any, str], Profile]:
    def parse(value: Any, where: str) -> Profile:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise SpecError(f"{where}: expected a number of {unit}, <time>:<value> steps or a CSV, got {value!r}")
        try:
            profile = Profile.parse(value, where)
        except ProfileError as exc:
            raise SpecError(str(exc)) from None
        if min(profile.values) < 0:
            raise SpecError(f"{where}: {what}: expected values >= 0 {unit}, got {min(profile.values):g} {unit}")
        return profile

    return parse


def flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise SpecError(f"{where}: expected true or false, got {value!r}")
    return value


# Every Scenario field, by its name, with how a spec value becomes the field's value.
SCENARIO_FIELDS: dict[str, Callable[[Any, str], Any]] = {
    "method": _method,
    "speed": _profile("the drive turns forward only", "rpm"),
    "load": _profile("the load opposes the rotation", "N.m"),
    "stop_time": _number(0, True, "seconds"),
    "step_size": _number(0, True, "seconds"),
    "speed_mode": _choice("free", "held"),
    "control_mode": _choice("speed", "torque"),
    "pwm": _choice("carrier", "average"),
    "start_at_operating_point": flag,
    "friction": _number(0, False, "N.m.s/rad"),
}
# the unit of each numeric field, for the axes of the sweep's plots
FIELD_UNITS = {"speed": "rpm", "load": "N.m", "stop_time": "s", "step_size": "s", "friction": "N.m.s/rad"}
# what each field sets on the map's FMUs (drive.options' names)
FIELD_OPTIONS = {"method", "speed", "load", "pwm", "speed_mode", "control_mode"}


def unknown_name(name: str, where: str) -> SpecError:
    near = difflib.get_close_matches(name, list(SCENARIO_FIELDS))
    hint = f"; did you mean {' or '.join(near)}?" if near else ""
    return SpecError(
        f"{where}: '{name}' is neither a scenario field ({', '.join(SCENARIO_FIELDS)}) nor an FMU "
        f"parameter <fmu>.<parameter>{hint}"
    )


# ------------------------------------------------------------------------------------- tables
def table_of(value: Any, where: str, expected: str) -> dict[str, Any]:
    """A TOML table the spec needs (a section, an entry of [[zip]]): anything else is a SpecError."""
    if not isinstance(value, dict):
        raise SpecError(f"{where}: expected {expected}, got {value!r}")
    return value


def list_of(value: Any, where: str, expected: str) -> list[Any]:
    """A TOML array the spec needs (point numbers, signal names): anything else is a SpecError."""
    if not isinstance(value, list):
        raise SpecError(f"{where}: expected {expected}, got {value!r}")
    return value


def flatten(table: Mapping[str, Any], where: str, ranges: bool = True) -> dict[str, Any]:
    """TOML's dotted keys (plant.R = ...) nest; the spec's names are flat ("plant.R")."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        is_range = ranges and isinstance(value, dict) and bool(set(value) & RANGE_KEYS)
        if isinstance(value, dict) and not is_range and key not in SCENARIO_FIELDS:
            for inner, v in value.items():
                if isinstance(v, dict) and not (ranges and set(v) & RANGE_KEYS):
                    raise SpecError(f"{where}: {key}.{inner}: expected <fmu>.<parameter> or a scenario field")
                out[f"{key}.{inner}"] = v
        else:
            out[key] = value
    return out


# --------------------------------------------------------------------------------------- axes
def axis_values(value: Any, where: str) -> list[Any]:
    """An axis's values: a list; {from, to, num} (evenly spaced, both ends); {from, to, num,
    log = true} (evenly spaced in log); {from, to, step} (from, from + step, ... up to to)."""
    if isinstance(value, list):
        if not value:
            raise SpecError(f"{where}: an axis needs at least one value")
        return value
    if not isinstance(value, dict):
        return [value]
    unknown = set(value) - RANGE_KEYS
    if unknown:
        raise SpecError(f"{where}: unknown range key {', '.join(sorted(unknown))}; expected from, to and num or step")
    if "from" not in value or "to" not in value:
        raise SpecError(f"{where}: a range needs from and to, and num or step")
    start, stop = value["from"], value["to"]
    for key, v in (("from", start), ("to", stop)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SpecError(f"{where}: {key}: expected a finite number, got {v!r}")
    log = flag(value.get("log", False), f"{where}: log")
    if ("num" in value) == ("step" in value):
        raise SpecError(f"{where}: a range needs num (how many values) or step (their spacing), one of them")
    if "num" in value:
        return _by_number(start, stop, value["num"], log, where)
    if log:
        raise SpecError(f"{where}: a log range takes num, not step")
    return _by_step(start, stop, value["step"], where)


def _by_number(start: float, stop: float, num: Any, log: bool, where: str) -> list[Any]:
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise SpecError(f"{where}: num: expected a whole number >= 1, got {num!r}")
    if log:
        if start <= 0 or stop <= 0:
            raise SpecError(f"{where}: a log range needs from and to > 0, got {start:g} and {stop:g}")
        ratio = (stop / start) ** (1 / (num - 1)) if num > 1 else 1.0
        values = [start * ratio**k for k in range(num)]
        values[-1] = float(stop) if num > 1 else float(start)
        return values
    if num == 1:
        return [float(start)]
    return [start + (stop - start) * k / (num - 1) for k in range(num)]


def _by_step(start: float, stop: float, step: Any, where: str) -> list[Any]:
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not (math.isfinite(step) and step > 0):
        raise SpecError(f"{where}: step: expected a number > 0, got {step!r}")
    if stop < start:
        raise SpecError(f"{where}: a range with step needs to >= from, got {start:g} and {stop:g}")
    count = int(math.floor((stop - start) / step * (1 + 1e-12) + 1e-9)) + 1
    if count > 100_000:
        raise SpecError(f"{where}: {count} values; expected at most 100000")
    return [start + k * step for k in range(count)]  # whole numbers stay whole
