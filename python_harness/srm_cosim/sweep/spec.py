"""`srm-cosim sweep SPEC.toml`: operating-point and parameter sweeps on the engine (engine.py).

The spec (docs/sweep.md) names the base run (our FMUs, a connection map or an SSP, and the
scenario's fixed values), the axes (scenario fields and FMU parameters: lists, ranges, log
ranges, zipped axes), the figures to collect, the points whose traces to keep and the summary
plots. Everything in it is checked before anything runs: an unknown scenario field, FMU or
parameter, or a value of the wrong type, is one SpecError naming the entry."""

from __future__ import annotations

import csv
import difflib
import itertools
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from srm_cosim.cosim.connections import ConnectionMap, MapError, load_map, validate
from srm_cosim.drive.options import check_sets, method_number
from srm_cosim.drive.run import check_overrides, machine_geometry, run_length, scenario_settings
from srm_cosim.drive.scenario import (
    DEFAULT_CONTROLLER,
    DEFAULT_PLANT,
    METHOD_NAMES,
    Profile,
    ProfileError,
    Scenario,
    default_map,
)
from srm_cosim.fmi.fmu import model_description
from srm_cosim.sweep.engine import FIGURES, Base, Cache, Engine, Point, Row, Stats, SweepInterrupted

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

RANGE_KEYS = {"from", "to", "num", "step", "log"}
PLOT_KINDS = ("heatmap", "lines")
BASE_RUN_KEYS = ("plant", "controller", "connections", "ssp", "parameter_set", "coupling", "allow_unit_mismatch")
SSP_FIELDS = ("stop_time", "step_size")  # what a sweep over an SSP may set: the SSP carries the rest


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
    except Exception as exc:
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


def _flag(value: Any, where: str) -> bool:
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
    "start_at_operating_point": _flag,
    "friction": _number(0, False, "N.m.s/rad"),
}
# what each field sets on the map's FMUs (cli.OPTION_TARGETS' names)
FIELD_OPTIONS = {"method", "speed", "load", "pwm", "speed_mode", "control_mode"}


# ----------------------------------------------------------------------------------- the spec
@dataclass
class Axis:
    """One dimension of the sweep: one name, or several zipped (they move together)."""

    names: tuple[str, ...]
    values: list[tuple[Any, ...]]


@dataclass
class PlotSpec:
    x: str
    y: str | None
    figure: str
    kind: str
    where: dict[str, Any] = field(default_factory=dict)

    @property
    def file_name(self) -> str:
        parts = [self.kind, self.figure, self.x] + ([self.y] if self.y else [])
        parts += [f"{k}={v}" for k, v in self.where.items()]
        safe = "_".join(parts)
        return "".join(c if c.isalnum() or c in "-_=." else "-" for c in safe) + ".png"


@dataclass
class SweepSpec:
    origin: str
    base: Base
    scenario: Scenario  # the base scenario (the fixed fields over Scenario's defaults)
    fixed: dict[str, Any]  # the scenario fields [base] gives
    sets: dict[str, dict[str, Any]]  # FMU parameters of every point
    axes: list[Axis]
    figures: list[str]
    plots: list[PlotSpec] = field(default_factory=list)
    trace_points: set[int] = field(default_factory=set)
    trace_where: list[dict[str, Any]] = field(default_factory=list)
    trace_signals: tuple[str, ...] = ()
    output: Path = Path("results") / "sweep"
    cache: Path | None = None
    ssp: bool = False

    @property
    def names(self) -> list[str]:
        return [name for axis in self.axes for name in axis.names]

    def axis_values(self, name: str) -> list[Any]:
        for axis in self.axes:
            if name in axis.names:
                k = axis.names.index(name)
                return [v[k] for v in axis.values]
        raise KeyError(name)

    def points(self) -> list[Point]:
        """Every point of the sweep: the product of the axes, the first one slowest."""
        geometry = machine_geometry(self.base.cmap)
        out = []
        for index, combo in enumerate(itertools.product(*(axis.values for axis in self.axes))):
            values: dict[str, Any] = {}
            for axis, vals in zip(self.axes, combo):
                values.update(zip(axis.names, vals))
            fields = dict(self.fixed)
            overrides = {fmu: dict(v) for fmu, v in self.sets.items()}
            for name, value in values.items():
                if name in SCENARIO_FIELDS:
                    fields[name] = SCENARIO_FIELDS[name](value, name)
                else:
                    fmu, _, var = name.partition(".")
                    overrides.setdefault(fmu, {})[var] = value
            scenario = replace(self.scenario, **fields)
            if "stop_time" not in fields and not self.ssp:
                if geometry is None:
                    raise SpecError(
                        f"{self.origin}: stop_time: none of the FMUs ships machine data to derive the run "
                        "length from; give stop_time in [base] or as an axis"
                    )
                scenario = replace(
                    scenario, stop_time=run_length(scenario.speed.initial(), geometry, scenario.step_size)
                )
            keep = self._keeps(index, values)
            out.append(
                Point(
                    scenario,
                    overrides,
                    values,
                    keep="traces" if keep else "figures",
                    signals=self.trace_signals,
                )
            )
        return out

    def _keeps(self, index: int, values: Mapping[str, Any]) -> bool:
        if index in self.trace_points:
            return True
        return any(all(values.get(k) == v for k, v in where.items()) for where in self.trace_where)


def _flatten(table: Mapping[str, Any], where: str, ranges: bool = True) -> dict[str, Any]:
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
    log = value.get("log", False)
    if not isinstance(log, bool):
        raise SpecError(f"{where}: log: expected true or false, got {log!r}")
    if ("num" in value) == ("step" in value):
        raise SpecError(f"{where}: a range needs num (how many values) or step (their spacing), one of them")
    if "num" in value:
        num = value["num"]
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
    if log:
        raise SpecError(f"{where}: a log range takes num, not step")
    step = value["step"]
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not (math.isfinite(step) and step > 0):
        raise SpecError(f"{where}: step: expected a number > 0, got {step!r}")
    if stop < start:
        raise SpecError(f"{where}: a range with step needs to >= from, got {start:g} and {stop:g}")
    count = int(math.floor((stop - start) / step * (1 + 1e-12) + 1e-9)) + 1
    if count > 100_000:
        raise SpecError(f"{where}: {count} values; expected at most 100000")
    return [start + k * step for k in range(count)]  # whole numbers stay whole


def _base_map(base: Mapping[str, Any], folder: Path, origin: str) -> tuple[ConnectionMap, Any]:
    """The map of the base run, and the SspSystem when it is an SSP."""
    given = [k for k in ("connections", "ssp") if k in base]
    if len(given) > 1 or (given and ({"plant", "controller"} & set(base))):
        raise SpecError(f"{origin}: base: give one of plant/controller, connections or ssp")

    def path(key: str) -> Path:
        value = base[key]
        if not isinstance(value, str):
            raise SpecError(f"{origin}: base.{key}: expected a file path, got {value!r}")
        p = Path(value)
        return p if p.is_absolute() else folder / p

    if "parameter_set" in base and "ssp" not in base:
        raise SpecError(f"{origin}: base.parameter_set: only with base.ssp")
    if "connections" in base:
        return load_map(path("connections")), None
    if "ssp" in base:
        from srm_cosim.interop.ssp import read_ssp

        system = read_ssp(path("ssp"), base.get("parameter_set"))
        return system.cmap, system
    plant = path("plant") if "plant" in base else DEFAULT_PLANT
    controller = path("controller") if "controller" in base else DEFAULT_CONTROLLER
    return default_map(plant, controller), None


def _unknown(name: str, where: str) -> SpecError:
    near = difflib.get_close_matches(name, list(SCENARIO_FIELDS))
    hint = f"; did you mean {' or '.join(near)}?" if near else ""
    return SpecError(
        f"{where}: '{name}' is neither a scenario field ({', '.join(SCENARIO_FIELDS)}) nor an FMU "
        f"parameter <fmu>.<parameter>{hint}"
    )


def load_spec(path: str | Path, output: Path | None = None) -> SweepSpec:
    """Reads and checks a spec file; relative paths in it are relative to its folder."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"sweep spec '{path}' does not exist (expected a TOML file)")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    return spec_from_dict(data, origin=str(path), folder=path.parent, output=output)


def spec_from_dict(
    data: Mapping[str, Any], *, origin: str = "<spec>", folder: Path = Path("."), output: Path | None = None
) -> SweepSpec:
    """A spec from its TOML tables; every fault is a SpecError that starts with `origin`."""
    try:
        return _spec_from_dict(data, origin, folder, output)
    except SpecError:
        raise
    except MapError as exc:  # the map's, an SSP's, an FMU's file: named, but not where in the spec
        raise SpecError(f"{origin}: {exc}") from None


def _spec_from_dict(data: Mapping[str, Any], origin: str, folder: Path, output: Path | None) -> SweepSpec:
    unknown = set(data) - {"base", "axes", "zip", "figures", "traces", "plot", "output", "cache"}
    if unknown:
        raise SpecError(
            f"{origin}: unknown section {', '.join(sorted(unknown))}; expected base, axes, zip, figures, traces, "
            "plot, output, cache"
        )
    base_table = dict(data.get("base", {}))
    cmap, system = _base_map(base_table, folder, origin)
    descriptions = {name: model_description(spec.path) for name, spec in cmap.fmus.items()}
    coupling = base_table.get("coupling")
    if coupling is not None and coupling not in ("jacobi", "gauss-seidel"):
        raise SpecError(f"{origin}: base.coupling: expected jacobi or gauss-seidel, got {coupling!r}")
    allow = _flag(base_table.get("allow_unit_mismatch", False), f"{origin}: base.allow_unit_mismatch")
    sets: dict[str, dict[str, Any]] = {}
    for name, value in _flatten(base_table.pop("set", {}), f"{origin}: base.set", ranges=False).items():
        fmu, dot, var = name.partition(".")
        if not (dot and fmu and var):
            raise SpecError(f"{origin}: base.set.{name}: expected <fmu>.<parameter> = value, e.g. plant.U_dc = 300")
        sets.setdefault(fmu, {})[var] = value
    fixed: dict[str, Any] = {}
    for name, value in base_table.items():
        if name in BASE_RUN_KEYS:
            continue
        if name not in SCENARIO_FIELDS:
            raise (
                _unknown(name, f"{origin}: base")
                if "." not in name
                else SpecError(f"{origin}: base.{name}: FMU parameters of every point go in [base.set]")
            )
        fixed[name] = SCENARIO_FIELDS[name](value, f"{origin}: base.{name}")

    # the axes: [axes] in their order, then each [[zip]]
    axes: list[Axis] = []
    for name, value in _flatten(data.get("axes", {}), f"{origin}: axes").items():
        axes.append(Axis((name,), [(v,) for v in axis_values(value, f"{origin}: axes.{name}")]))
    zips = data.get("zip", [])
    if not isinstance(zips, list):
        raise SpecError(f"{origin}: zip: expected [[zip]] tables of names and equally long lists")
    for n, table in enumerate(zips, start=1):
        flat = _flatten(table, f"{origin}: zip #{n}")
        if len(flat) < 2:
            raise SpecError(f"{origin}: zip #{n}: expected two or more names that move together")
        columns = {name: axis_values(value, f"{origin}: zip #{n}.{name}") for name, value in flat.items()}
        lengths = {name: len(v) for name, v in columns.items()}
        if len(set(lengths.values())) != 1:
            sizes = ", ".join(f"{k} {v}" for k, v in lengths.items())
            raise SpecError(f"{origin}: zip #{n}: the lists must be equally long, got {sizes}")
        axes.append(Axis(tuple(columns), [tuple(row) for row in zip(*columns.values())]))
    seen: set[str] = set()
    for axis in axes:
        for name in axis.names:
            if name in seen:
                raise SpecError(f"{origin}: '{name}' is swept twice (in [axes] or a [[zip]])")
            seen.add(name)
            if name in fixed or name in {f"{f}.{v}" for f, vs in sets.items() for v in vs}:
                raise SpecError(f"{origin}: '{name}' is both fixed in [base] and an axis; give it in one place")

    # every value of every axis, checked as the points will use it
    fmu_values: dict[str, dict[str, list[Any]]] = {}
    for axis in axes:
        for k, name in enumerate(axis.names):
            where = f"{origin}: axes.{name}"
            if name in SCENARIO_FIELDS:
                if system is not None and name not in SSP_FIELDS:
                    raise SpecError(
                        f"{where}: the SSP sets this; a sweep over an SSP takes {', '.join(SSP_FIELDS)} and FMU "
                        "parameters"
                    )
                for row in axis.values:
                    SCENARIO_FIELDS[name](row[k], where)
            elif "." in name:
                fmu, _, var = name.partition(".")
                fmu_values.setdefault(fmu, {})[var] = [row[k] for row in axis.values]
            else:
                raise _unknown(name, f"{origin}: axes")
    if system is not None:
        clash = sorted(set(fixed) - set(SSP_FIELDS))
        if clash:
            raise SpecError(f"{origin}: base.{clash[0]}: the SSP sets this (choose its parameter_set, or [base.set])")
    check_sets(sets, descriptions, option=f"{origin}: base.set")
    for fmu, variables in fmu_values.items():
        for var, values in variables.items():
            for value in values:
                check_sets({fmu: {var: value}}, descriptions, option=f"{origin}: axes")

    if system is not None:
        from srm_cosim.interop.ssp import scenario_of

        scenario = scenario_of(system, fixed.get("stop_time"))
    else:
        scenario = Scenario()
    scenario = replace(scenario, **fixed)
    base = Base(cmap, coupling=coupling, apply_scenario=system is None, allow_unit_mismatch=allow)
    _check_map(base, scenario, sets, fmu_values, set(fixed) | seen, origin)

    figures = data.get("figures", list(FIGURES))
    if not isinstance(figures, list) or not figures:
        raise SpecError(f"{origin}: figures: expected a list of names from {', '.join(FIGURES)}")
    for name in figures:
        if name not in FIGURES:
            near = difflib.get_close_matches(str(name), FIGURES)
            hint = f"; did you mean {' or '.join(near)}?" if near else ""
            raise SpecError(f"{origin}: figures: unknown figure {name!r} (expected {', '.join(FIGURES)}){hint}")
    spec = SweepSpec(origin, base, scenario, fixed, sets, axes, list(figures), ssp=system is not None)
    _traces(spec, data.get("traces", {}), descriptions)
    spec.plots = [_plot(spec, table, n) for n, table in enumerate(data.get("plot", []), start=1)]
    out = data.get("output")
    spec.output = output or (
        Path(os.path.normpath(folder / out)) if isinstance(out, str) else Path("results") / "sweep"
    )
    cache = data.get("cache")
    spec.cache = Path(os.path.normpath(folder / cache)) if isinstance(cache, str) else None
    return spec


def _check_map(
    base: Base,
    scenario: Scenario,
    sets: Mapping[str, Mapping[str, Any]],
    fmu_values: Mapping[str, Mapping[str, list[Any]]],
    given: set[str],
    origin: str,
) -> None:
    """What run_drive would refuse at every point, refused once before anything runs."""
    from srm_cosim.drive.options import check_map_conflicts

    cmap = base.cmap
    if base.apply_scenario and cmap.origin != "default map":
        try:
            check_map_conflicts(cmap, {name for name in given if name in FIELD_OPTIONS})
        except MapError as exc:
            raise SpecError(f"{origin}: {str(exc).lstrip('-')}") from None
    inputs, _ = scenario_settings(cmap, scenario, base.coupling) if base.apply_scenario else ([], {})
    every = {fmu: dict(values) for fmu, values in sets.items()}
    for fmu, variables in fmu_values.items():
        every.setdefault(fmu, {}).update({var: values[0] for var, values in variables.items()})
    check_overrides(cmap, inputs, every, option=f"{origin}:")
    descriptions = {name: model_description(spec.path) for name, spec in cmap.fmus.items()}
    validate(cmap, descriptions, {(s.fmu, s.variable) for s in inputs}, allow_unit_mismatch=base.allow_unit_mismatch)


def _traces(spec: SweepSpec, table: Any, descriptions: Mapping[str, Any]) -> None:
    where = f"{spec.origin}: traces"
    if not isinstance(table, dict):
        raise SpecError(f"{where}: expected a [traces] table with points, where and signals")
    unknown = set(table) - {"points", "where", "signals"}
    if unknown:
        raise SpecError(f"{where}: unknown key {', '.join(sorted(unknown))}; expected points, where, signals")
    total = math.prod(len(axis.values) for axis in spec.axes)
    for index in table.get("points", []):
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < total:
            raise SpecError(f"{where}.points: expected point numbers 0..{total - 1}, got {index!r}")
        spec.trace_points.add(index)
    matches = table.get("where", [])
    if isinstance(matches, dict):
        matches = [matches]
    for match in matches:
        _check_where(spec, match, f"{where}.where")
        spec.trace_where.append(_flatten(match, where, ranges=False))
    for signal in table.get("signals", []):
        fmu, dot, var = str(signal).partition(".")
        md = descriptions.get(fmu)
        outputs = {v.name for v in md.modelVariables if v.causality == "output"} if md else set()
        if not dot or var not in outputs:
            raise SpecError(f"{where}.signals: {signal!r} is not an output <fmu>.<output> of the run's FMUs")
    spec.trace_signals = tuple(str(s) for s in table.get("signals", []))


def _check_where(spec: SweepSpec, match: Any, where: str) -> None:
    if not isinstance(match, dict) or not match:
        raise SpecError(f"{where}: expected a table of axis = value, e.g. {{ speed = 400 }}")
    for name, value in _flatten(match, where, ranges=False).items():
        if name not in spec.names:
            raise SpecError(f"{where}: '{name}' is not an axis of the sweep (axes: {', '.join(spec.names)})")
        if value not in spec.axis_values(name):
            raise SpecError(f"{where}: {name} = {value!r} is not one of the axis's values")


def _plot(spec: SweepSpec, table: Any, n: int) -> PlotSpec:
    where = f"{spec.origin}: plot #{n}"
    if not isinstance(table, dict):
        raise SpecError(f"{where}: expected [[plot]] tables with x, y, figure and kind")
    unknown = set(table) - {"x", "y", "figure", "kind", "where"}
    if unknown:
        raise SpecError(f"{where}: unknown key {', '.join(sorted(unknown))}; expected x, y, figure, kind, where")
    kind = table.get("kind", "heatmap")
    if kind not in PLOT_KINDS:
        raise SpecError(f"{where}: kind: expected heatmap or lines, got {kind!r}")
    x, y = table.get("x"), table.get("y")
    for key, name in (("x", x), ("y", y)):
        if name is None and (key == "x" or kind == "heatmap"):
            raise SpecError(f"{where}: {key}: expected an axis of the sweep ({', '.join(spec.names)})")
        if name is not None and name not in spec.names:
            raise SpecError(f"{where}: {key}: '{name}' is not an axis of the sweep (axes: {', '.join(spec.names)})")
    figure = table.get("figure")
    if figure not in spec.figures:
        raise SpecError(f"{where}: figure: expected one of the figures collected ({', '.join(spec.figures)})")
    match = table.get("where", {})
    if match:
        _check_where(spec, match, f"{where}.where")
    match = _flatten(match, where, ranges=False)
    free = [
        name
        for name in spec.names
        if name not in (x, y) and name not in match and len(set(map(repr, spec.axis_values(name)))) > 1
    ]
    if free:
        raise SpecError(
            f"{where}: the axis {', '.join(free)} varies too; fix it with where = {{ {free[0]} = ... }} "
            "(one plot per value: several [[plot]] tables)"
        )
    return PlotSpec(str(x), None if y is None else str(y), str(figure), str(kind), match)


# ------------------------------------------------------------------------------------ running
@dataclass
class SweepResult:
    spec: SweepSpec
    rows: list[Row]
    stats: Stats
    wall_s: float
    written: list[Path]
    interrupted: bool = False

    def table(self) -> list[dict[str, Any]]:
        return [row.record(self.spec.figures) for row in self.rows]


def run_sweep(
    spec: SweepSpec | str | Path,
    *,
    output: Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    client: Any = None,
    fresh: bool = False,
    progress: bool = True,
    plots: bool = True,
    on_row: Callable[[Row], None] | None = None,
    say: Callable[[str], None] | None = None,
) -> SweepResult:
    """Runs a sweep (a spec, or a spec file) and writes its table (sweep.csv; sweep.parquet when
    pyarrow is there), its plots and the traces asked for; returns the rows. Ctrl-C writes the
    table of the points finished so far and raises KeyboardInterrupt; a rerun continues."""
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec, output)
    elif output is not None:
        spec = replace(spec, output=output)
    out = spec.output
    if out.exists() and not out.is_dir():
        raise SpecError(f"output {out}: is a file, expected a folder for the results")
    out.mkdir(parents=True, exist_ok=True)
    cache = Cache(spec.cache or out / "cache")
    if fresh:
        cache.clear()
    points = spec.points()
    start = time.perf_counter()
    with Engine(scheduler=scheduler, workers=workers, serial=serial, client=client, progress=progress, say=say) as e:
        try:
            rows = e.run(spec.base, points, cache=cache, on_row=on_row)
            interrupted = False
        except SweepInterrupted as exc:
            rows, interrupted = exc.rows, True
        stats = e.stats
    result = SweepResult(spec, rows, stats, time.perf_counter() - start, [], interrupted)
    result.written = write_table(result.table(), out / "sweep")
    if plots and not interrupted and spec.plots:
        from srm_cosim.report.sweep import plot_sweep

        result.written += [plot_sweep(spec, result.table(), p, out / p.file_name) for p in spec.plots]
    if interrupted:
        raise SweepStopped(result)
    return result


class SweepStopped(KeyboardInterrupt):
    """Ctrl-C: `result` has the rows finished (and written) until then."""

    def __init__(self, result: SweepResult):
        super().__init__("interrupted")
        self.result = result


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # every bit: the table reads back as the run computed it
    return value


def write_table(table: Sequence[dict[str, Any]], stem: Path) -> list[Path]:
    """stem.csv always; stem.parquet too when pyarrow can be imported."""
    names: list[str] = []
    for row in table:
        names += [k for k in row if k not in names]
    csv_path = stem.with_suffix(".csv")
    with csv_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=names, lineterminator="\n")
        writer.writeheader()
        for row in table:
            writer.writerow({k: _cell(row.get(k)) for k in names})
    written = [csv_path]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    columns = {}
    for name in names:
        column = [row.get(name) for row in table]
        kinds = {type(v) for v in column if v is not None}
        if kinds <= {int, float} and kinds != {int, float}:
            columns[name] = column
        elif kinds <= {int, float}:
            columns[name] = [None if v is None else float(v) for v in column]
        elif kinds == {bool}:
            columns[name] = column
        else:
            columns[name] = [None if v is None else str(v) for v in column]
    parquet = stem.with_suffix(".parquet")
    pq.write_table(pa.table(columns), parquet)
    written.append(parquet)
    return written


def describe(result: SweepResult) -> str:
    s, total = result.stats, len(result.spec.points()) if result.interrupted else len(result.rows)
    failed = sum(row.status != "ok" for row in result.rows)
    done = len(result.rows)
    head = f"{done} of {total} points" if result.interrupted else f"{done} points"
    return (
        f"{head}: {done - failed} ok, {failed} failed ({s.ran} run now, {s.reused} from the cache) "
        f"in {result.wall_s:.1f} s"
    )


def method_label(value: Any) -> str:
    """A method axis value as the table prints it (DPTC)."""
    try:
        return METHOD_NAMES[method_number(str(value))]
    except Exception:
        return str(value)
