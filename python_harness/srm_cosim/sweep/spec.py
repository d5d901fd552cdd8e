"""The sweep spec (docs/sweep.md): the base run (our FMUs, a connection map or an SSP, and the
scenario's fixed values), the axes (scenario fields and FMU parameters: lists, ranges, log
ranges, zipped axes), the figures to collect, the points whose traces to keep and the summary
plots. Everything in it is checked before anything runs: an unknown scenario field, FMU or
parameter, or a value of the wrong type, is one SpecError naming the entry (values.py says
what the values mean)."""

from __future__ import annotations

import difflib
import itertools
import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from srm_cosim.cosim.connections import ConnectionMap, load_map, validate
from srm_cosim.drive.options import check_map_conflicts, check_sets
from srm_cosim.drive.run import check_overrides, machine_geometry, run_length, scenario_settings
from srm_cosim.drive.scenario import DEFAULT_CONTROLLER, DEFAULT_PLANT, Scenario, default_map
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import model_description
from srm_cosim.interop.ssp import SspSystem, read_ssp, scenario_of
from srm_cosim.machine.geometry import Geometry
from srm_cosim.sweep.points import FIGURES, Base, Point
from srm_cosim.sweep.values import (
    FIELD_OPTIONS,
    FIELD_UNITS,
    SCENARIO_FIELDS,
    SpecError,
    axis_values,
    flag,
    flatten,
    list_of,
    table_of,
    unknown_name,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

SECTIONS = ("base", "axes", "zip", "figures", "traces", "plot", "output", "cache")
PLOT_KINDS = ("heatmap", "lines")
BASE_RUN_KEYS = ("plant", "controller", "connections", "ssp", "parameter_set", "coupling", "allow_unit_mismatch")
SSP_FIELDS = ("stop_time", "step_size")  # what a sweep over an SSP may set: the SSP carries the rest
FmuValues = dict[str, dict[str, list[Any]]]  # an axis's FMU parameters: fmu -> variable -> values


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

    def axis_unit(self, name: str) -> str | None:
        """The unit of an axis: a scenario field's (FIELD_UNITS), an FMU parameter's as its model
        description declares it ("plant.R": Ohm); None when it has none (a method, a choice)."""
        if name in FIELD_UNITS:
            return FIELD_UNITS[name]
        fmu, _, variable = name.partition(".")
        spec = self.base.cmap.fmus.get(fmu)
        if not variable or spec is None or not spec.path.is_file():
            return None
        var = next((v for v in model_description(spec.path).modelVariables if v.name == variable), None)
        if var is None:
            return None
        return var.unit or (var.declaredType.unit if var.declaredType is not None else None)

    def axis_label(self, name: str) -> str:
        """'speed [rpm]', 'plant.R [Ohm]', 'method'."""
        unit = self.axis_unit(name)
        return f"{name} [{unit}]" if unit else name

    def value_label(self, name: str, value: Any) -> str:
        """'load = 4 N.m', 'method = dptc'."""
        unit = self.axis_unit(name)
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        return f"{name} = {text}" + (f" {unit}" if unit and unit != "1" else "")

    def points(self) -> list[Point]:
        """Every point of the sweep: the product of the axes, the first one slowest."""
        geometry = machine_geometry(self.base.cmap)
        combos = itertools.product(*(axis.values for axis in self.axes))
        return [self._point(index, combo, geometry) for index, combo in enumerate(combos)]

    def _point(self, index: int, combo: tuple[tuple[Any, ...], ...], geometry: Geometry | None) -> Point:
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
            scenario = replace(scenario, stop_time=run_length(scenario.speed.initial(), geometry, scenario.step_size))
        keep = "traces" if self._keeps(index, values) else "figures"
        return Point(scenario, overrides, values, keep=keep, signals=self.trace_signals)

    def _keeps(self, index: int, values: Mapping[str, Any]) -> bool:
        if index in self.trace_points:
            return True
        return any(all(values.get(k) == v for k, v in where.items()) for where in self.trace_where)


# ------------------------------------------------------------------------------ reading a spec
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
    except UserError as exc:  # the map's, an SSP's, an FMU's file, a value: named, maybe not where in the spec
        message = str(exc)
        raise SpecError(message if message.startswith(f"{origin}: ") else f"{origin}: {message}") from None


def _spec_from_dict(data: Mapping[str, Any], origin: str, folder: Path, output: Path | None) -> SweepSpec:
    unknown = set(data) - set(SECTIONS)
    if unknown:
        raise SpecError(f"{origin}: unknown section {', '.join(sorted(unknown))}; expected {', '.join(SECTIONS)}")
    base_table = dict(table_of(data.get("base", {}), f"{origin}: base", "a [base] table"))
    cmap, system = _base_map(base_table, folder, origin)
    descriptions = {name: model_description(spec.path) for name, spec in cmap.fmus.items()}
    coupling = base_table.get("coupling")
    if coupling is not None and coupling not in ("jacobi", "gauss-seidel"):
        raise SpecError(f"{origin}: base.coupling: expected jacobi or gauss-seidel, got {coupling!r}")
    allow = flag(base_table.get("allow_unit_mismatch", False), f"{origin}: base.allow_unit_mismatch")
    sets = _base_sets(base_table.pop("set", {}), origin)
    fixed = _base_fields(base_table, origin)
    axes = _axes(data, origin)
    swept = _check_swept_once(axes, fixed, sets, origin)
    fmu_values = _check_axis_values(axes, system is not None, origin)
    if system is not None:
        clash = sorted(set(fixed) - set(SSP_FIELDS))
        if clash:
            raise SpecError(f"{origin}: base.{clash[0]}: the SSP sets this (choose its parameter_set, or [base.set])")
    check_sets(sets, descriptions, option=f"{origin}: base.set")
    for fmu, variables in fmu_values.items():
        for var, values in variables.items():
            for value in values:
                check_sets({fmu: {var: value}}, descriptions, option=f"{origin}: axes")
    scenario = replace(Scenario() if system is None else scenario_of(system, fixed.get("stop_time")), **fixed)
    base = Base(cmap, coupling=coupling, apply_scenario=system is None, allow_unit_mismatch=allow)
    _check_map(base, scenario, sets, fmu_values, set(fixed) | swept, origin)
    figures = _figures(data.get("figures", list(FIGURES)), origin)
    spec = SweepSpec(origin, base, scenario, fixed, sets, axes, figures, ssp=system is not None)
    _traces(spec, data.get("traces", {}), descriptions)
    plots = list_of(data.get("plot", []), f"{origin}: plot", "[[plot]] tables with x, y, figure and kind")
    spec.plots = [_plot(spec, table, n) for n, table in enumerate(plots, start=1)]
    given = _folder(data, "output", folder, origin)
    spec.output = output or given or Path("results") / "sweep"
    spec.cache = _folder(data, "cache", folder, origin)
    return spec


# ------------------------------------------------------------------------------------ [base]
def _base_map(base: Mapping[str, Any], folder: Path, origin: str) -> tuple[ConnectionMap, SspSystem | None]:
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
        system = read_ssp(path("ssp"), base.get("parameter_set"))
        return system.cmap, system
    plant = path("plant") if "plant" in base else DEFAULT_PLANT
    controller = path("controller") if "controller" in base else DEFAULT_CONTROLLER
    return default_map(plant, controller), None


def _base_sets(table: Any, origin: str) -> dict[str, dict[str, Any]]:
    """[base.set]: the FMU parameters of every point, per FMU."""
    where = f"{origin}: base.set"
    sets: dict[str, dict[str, Any]] = {}
    for name, value in flatten(table_of(table, where, "a table of <fmu>.<parameter> = value"), where, False).items():
        fmu, dot, var = name.partition(".")
        if not (dot and fmu and var):
            raise SpecError(f"{where}.{name}: expected <fmu>.<parameter> = value, e.g. plant.U_dc = 300")
        sets.setdefault(fmu, {})[var] = value
    return sets


def _base_fields(base: Mapping[str, Any], origin: str) -> dict[str, Any]:
    """The scenario fields [base] fixes for every point, as the scenario takes them."""
    fixed: dict[str, Any] = {}
    for name, value in base.items():
        if name in BASE_RUN_KEYS:
            continue
        if name not in SCENARIO_FIELDS:
            if "." in name:
                raise SpecError(f"{origin}: base.{name}: FMU parameters of every point go in [base.set]")
            raise unknown_name(name, f"{origin}: base")
        fixed[name] = SCENARIO_FIELDS[name](value, f"{origin}: base.{name}")
    return fixed


# ------------------------------------------------------------------------------------ the axes
def _axes(data: Mapping[str, Any], origin: str) -> list[Axis]:
    """[axes] in their order, then each [[zip]] (names that move together: one axis)."""
    table = table_of(data.get("axes", {}), f"{origin}: axes", "an [axes] table of name = values")
    axes = [
        Axis((name,), [(v,) for v in axis_values(value, f"{origin}: axes.{name}")])
        for name, value in flatten(table, f"{origin}: axes").items()
    ]
    zips = list_of(data.get("zip", []), f"{origin}: zip", "[[zip]] tables of names and equally long lists")
    for n, entry in enumerate(zips, start=1):
        where = f"{origin}: zip #{n}"
        flat = flatten(table_of(entry, where, "a table of names and equally long lists"), where)
        if len(flat) < 2:
            raise SpecError(f"{where}: expected two or more names that move together")
        columns = {name: axis_values(value, f"{where}.{name}") for name, value in flat.items()}
        lengths = {name: len(v) for name, v in columns.items()}
        if len(set(lengths.values())) != 1:
            sizes = ", ".join(f"{k} {v}" for k, v in lengths.items())
            raise SpecError(f"{where}: the lists must be equally long, got {sizes}")
        axes.append(Axis(tuple(columns), [tuple(row) for row in zip(*columns.values())]))
    return axes


def _check_swept_once(
    axes: list[Axis], fixed: Mapping[str, Any], sets: Mapping[str, Mapping[str, Any]], origin: str
) -> set[str]:
    """Each name swept by one axis and not fixed in [base] too; returns the names swept."""
    in_base = set(fixed) | {f"{fmu}.{var}" for fmu, variables in sets.items() for var in variables}
    seen: set[str] = set()
    for name in (name for axis in axes for name in axis.names):
        if name in seen:
            raise SpecError(f"{origin}: '{name}' is swept twice (in [axes] or a [[zip]])")
        seen.add(name)
        if name in in_base:
            raise SpecError(f"{origin}: '{name}' is both fixed in [base] and an axis; give it in one place")
    return seen


def _check_axis_values(axes: list[Axis], ssp: bool, origin: str) -> FmuValues:
    """Every value of every scenario-field axis, checked as the points will use it; returns the
    values of the FMU-parameter axes (checked against the FMUs after)."""
    fmu_values: FmuValues = {}
    for axis in axes:
        for k, name in enumerate(axis.names):
            where = f"{origin}: axes.{name}"
            if name in SCENARIO_FIELDS:
                if ssp and name not in SSP_FIELDS:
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
                raise unknown_name(name, f"{origin}: axes")
    return fmu_values


def _check_map(
    base: Base,
    scenario: Scenario,
    sets: Mapping[str, Mapping[str, Any]],
    fmu_values: FmuValues,
    given: set[str],
    origin: str,
) -> None:
    """What run_drive would refuse at every point, refused once before anything runs."""
    cmap = base.cmap
    if base.apply_scenario and cmap.origin != "default map":
        try:
            check_map_conflicts(cmap, {name for name in given if name in FIELD_OPTIONS})
        except UserError as exc:
            raise SpecError(f"{origin}: {str(exc).lstrip('-')}") from None
    inputs, _ = scenario_settings(cmap, scenario, base.coupling) if base.apply_scenario else ([], {})
    every = {fmu: dict(values) for fmu, values in sets.items()}
    for fmu, variables in fmu_values.items():
        every.setdefault(fmu, {}).update({var: values[0] for var, values in variables.items()})
    check_overrides(cmap, inputs, every, option=f"{origin}:")
    descriptions = {name: model_description(spec.path) for name, spec in cmap.fmus.items()}
    validate(cmap, descriptions, {(s.fmu, s.variable) for s in inputs}, allow_unit_mismatch=base.allow_unit_mismatch)


# -------------------------------------------------------------- figures, traces, plots, folders
def _figures(figures: Any, origin: str) -> list[str]:
    if not isinstance(figures, list) or not figures:
        raise SpecError(f"{origin}: figures: expected a list of names from {', '.join(FIGURES)}")
    for name in figures:
        if name not in FIGURES:
            near = difflib.get_close_matches(str(name), FIGURES)
            hint = f"; did you mean {' or '.join(near)}?" if near else ""
            raise SpecError(f"{origin}: figures: unknown figure {name!r} (expected {', '.join(FIGURES)}){hint}")
    return list(figures)


def _traces(spec: SweepSpec, table: Any, descriptions: Mapping[str, Any]) -> None:
    where = f"{spec.origin}: traces"
    table = table_of(table, where, "a [traces] table with points, where and signals")
    unknown = set(table) - {"points", "where", "signals"}
    if unknown:
        raise SpecError(f"{where}: unknown key {', '.join(sorted(unknown))}; expected points, where, signals")
    total = math.prod(len(axis.values) for axis in spec.axes)
    for index in list_of(table.get("points", []), f"{where}.points", "a list of point numbers"):
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < total:
            raise SpecError(f"{where}.points: expected point numbers 0..{total - 1}, got {index!r}")
        spec.trace_points.add(index)
    matches = table.get("where", [])
    if isinstance(matches, dict):
        matches = [matches]
    for match in list_of(matches, f"{where}.where", "a table of axis = value, or a list of them"):
        _check_where(spec, match, f"{where}.where")
        spec.trace_where.append(flatten(match, where, ranges=False))
    signals = list_of(table.get("signals", []), f"{where}.signals", "a list of <fmu>.<output> names")
    for signal in signals:
        fmu, dot, var = str(signal).partition(".")
        md = descriptions.get(fmu)
        outputs = {v.name for v in md.modelVariables if v.causality == "output"} if md else set()
        if not dot or var not in outputs:
            raise SpecError(f"{where}.signals: {signal!r} is not an output <fmu>.<output> of the run's FMUs")
    spec.trace_signals = tuple(str(s) for s in signals)


def _check_where(spec: SweepSpec, match: Any, where: str) -> None:
    if not isinstance(match, dict) or not match:
        raise SpecError(f"{where}: expected a table of axis = value, e.g. {{ speed = 400 }}")
    for name, value in flatten(match, where, ranges=False).items():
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
    match = flatten(match, where, ranges=False)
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


def _folder(data: Mapping[str, Any], key: str, folder: Path, origin: str) -> Path | None:
    """The spec's output or cache folder, relative to the spec's own folder; None when not given."""
    value = data.get(key)
    if value is None:
        return None
    if not isinstance(value, str):
        raise SpecError(f"{origin}: {key}: expected a folder path, got {value!r}")
    return Path(os.path.normpath(folder / value))
