"""The connection map: which FMUs take part, their parameters and constant inputs, and which
output feeds which input. Read from TOML or JSON, and validated against every model description
before anything runs: each fault is one MapError naming the map entry.

    [fmus.plant]
    path = "dist/SRMPlant.fmu"            # relative to the map file
    parameters = { speed_mode = 1 }
    inputs = { T_load = 0.0 }             # constant input values

    [connections]                         # output = input, or output = [inputs]
    "plant.i[1]" = "controller.i[1]"

    [coupling]                            # optional
    mode = "jacobi"                       # or "gauss-seidel"
    order = ["controller", "plant"]       # Gauss-Seidel order
    step_size = 1e-4
"""

from __future__ import annotations

import json
import sys
import warnings
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription, ScalarVariable

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

COUPLINGS = ("jacobi", "gauss-seidel")


class MapError(ValueError):
    """A connection map that cannot run; the message names the entry."""


class UnitMismatchWarning(UserWarning):
    """A connection joins variables declared with different units."""


@dataclass
class FmuSpec:
    name: str
    path: Path
    parameters: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    source_fmu: str
    source: str
    target_fmu: str
    target: str

    @property
    def label(self) -> str:
        return f'"{self.source_fmu}.{self.source}" = "{self.target_fmu}.{self.target}"'


@dataclass
class ConnectionMap:
    fmus: dict[str, FmuSpec]
    connections: list[Connection]
    coupling: str | None = None
    order: list[str] | None = None
    step_size: float | None = None
    origin: str = "<map>"


def _split(entry: str, label: str) -> tuple[str, str]:
    if not isinstance(entry, str) or "." not in entry:
        raise MapError(f"connections: {label}: expected '<fmu>.<variable>', got {entry!r}")
    fmu, var = entry.split(".", 1)
    return fmu, var


def map_from_dict(data: dict[str, Any], *, base_dir: Path = Path("."), origin: str = "<map>") -> ConnectionMap:
    """Builds a map from parsed TOML/JSON; relative FMU paths are taken from base_dir."""
    unknown = set(data) - {"fmus", "connections", "coupling"}
    if unknown:
        raise MapError(f"{origin}: unknown section(s) {sorted(unknown)}; expected fmus, connections, coupling")
    fmus: dict[str, FmuSpec] = {}
    for name, spec in (data.get("fmus") or {}).items():
        if "." in name:
            raise MapError(f"fmus.{name}: an FMU name may not contain '.'")
        if not isinstance(spec, dict) or "path" not in spec:
            raise MapError(f"fmus.{name}: expected a table with 'path' (and optional parameters, inputs)")
        extra = set(spec) - {"path", "parameters", "inputs"}
        if extra:
            raise MapError(f"fmus.{name}: unknown key(s) {sorted(extra)}; expected path, parameters, inputs")
        path = Path(spec["path"])
        fmus[name] = FmuSpec(
            name,
            path if path.is_absolute() else base_dir / path,
            dict(spec.get("parameters") or {}),
            dict(spec.get("inputs") or {}),
        )
    if not fmus:
        raise MapError(f"{origin}: the map names no FMU ([fmus.<name>] with a path)")
    connections = []
    for source, targets in (data.get("connections") or {}).items():
        for target in targets if isinstance(targets, list) else [targets]:
            label = f'"{source}" = "{target}"'
            sf, sv = _split(source, label)
            tf, tv = _split(target, label)
            connections.append(Connection(sf, sv, tf, tv))
    coupling = data.get("coupling") or {}
    mode = coupling.get("mode")
    if mode is not None and mode not in COUPLINGS:
        raise MapError(f"coupling.mode: expected one of {COUPLINGS}, got {mode!r}")
    step = coupling.get("step_size")
    if step is not None and not (isinstance(step, (int, float)) and step > 0):
        raise MapError(f"coupling.step_size: expected a positive number of seconds, got {step!r}")
    return ConnectionMap(fmus, connections, mode, coupling.get("order"), step, origin)


def load_map(path: str | Path) -> ConnectionMap:
    """Reads a TOML (.toml) or JSON (.json) connection map."""
    path = Path(path)
    if not path.is_file():
        raise MapError(f"connection map '{path}' does not exist")
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(path.read_text())
        else:
            data = tomllib.loads(path.read_text())
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise MapError(f"{path}: not valid {'JSON' if path.suffix.lower() == '.json' else 'TOML'}: {exc}") from None
    return map_from_dict(data, base_dir=path.parent, origin=str(path))


def _unit(var: ScalarVariable) -> str | None:
    if var.unit:
        return var.unit
    return var.declaredType.unit if var.declaredType is not None else None


Variables = Mapping[str, Mapping[str, ScalarVariable]]


def _lookup(variables: Variables, fmu: str, var: str, label: str) -> ScalarVariable:
    if fmu not in variables:
        raise MapError(f"{label}: no FMU named '{fmu}' in the map (FMUs: {', '.join(sorted(variables))})")
    if var not in variables[fmu]:
        raise MapError(f"{label}: {fmu} has no variable '{var}'")
    return variables[fmu][var]


def _check_connections(cmap: ConnectionMap, variables: Variables) -> tuple[dict[tuple[str, str], str], list[str]]:
    """Each connection joins a Real output to a Real input of another FMU, each input fed once.
    Returns who feeds each connected input, and the unit-mismatch notes."""
    notes: list[str] = []
    fed: dict[tuple[str, str], str] = {}
    for c in cmap.connections:
        src = _lookup(variables, c.source_fmu, c.source, f"connections: {c.label}")
        dst = _lookup(variables, c.target_fmu, c.target, f"connections: {c.label}")
        if src.causality != "output":
            raise MapError(
                f"connections: {c.label}: '{c.source}' of {c.source_fmu} has causality "
                f"'{src.causality}'; the left side must be an output"
            )
        if dst.causality != "input":
            raise MapError(
                f"connections: {c.label}: '{c.target}' of {c.target_fmu} has causality "
                f"'{dst.causality}'; the right side must be an input"
            )
        if src.type != dst.type:
            raise MapError(f"connections: {c.label}: type mismatch, {src.type} output to {dst.type} input")
        if src.type != "Real":
            raise MapError(f"connections: {c.label}: only Real connections are supported, this one is {src.type}")
        if (c.target_fmu, c.target) in fed:
            raise MapError(f"connections: {c.label}: input already fed by {fed[(c.target_fmu, c.target)]}")
        if c.source_fmu == c.target_fmu:
            raise MapError(f"connections: {c.label}: an FMU cannot feed itself")
        fed[(c.target_fmu, c.target)] = f'"{c.source_fmu}.{c.source}"'
        su, du = _unit(src), _unit(dst)
        if su != du:
            notes.append(f"connections: {c.label}: unit mismatch, '{su or 'none'}' to '{du or 'none'}'")
    return fed, notes


def _check_fmu_entries(
    cmap: ConnectionMap, variables: Variables, fed: Mapping[tuple[str, str], str], driven: Collection[tuple[str, str]]
) -> None:
    """Map parameters are parameters, map inputs are unconnected inputs, and every input of every
    FMU gets a value from somewhere."""
    for name, spec in cmap.fmus.items():
        for key, section in (("parameters", spec.parameters), ("inputs", spec.inputs)):
            wanted = "parameter" if key == "parameters" else "input"
            for var_name in section:
                var = _lookup(variables, name, var_name, f"fmus.{name}.{key}")
                if var.causality != wanted:
                    raise MapError(
                        f"fmus.{name}.{key}: '{var_name}' has causality '{var.causality}', expected {wanted}"
                    )
                if key == "inputs" and (name, var_name) in fed:
                    raise MapError(f"fmus.{name}.inputs: '{var_name}' is also connected from {fed[(name, var_name)]}")
        for var in variables[name].values():
            port = (name, var.name)
            if var.causality == "input" and port not in fed and var.name not in spec.inputs and port not in driven:
                raise MapError(
                    f"fmus.{name}: input '{var.name}' is not connected, has no value in "
                    f"[fmus.{name}.inputs] and is not driven by the scenario"
                )


def validate(
    cmap: ConnectionMap, descriptions: Mapping[str, ModelDescription], driven: Collection[tuple[str, str]] = frozenset()
) -> list[str]:
    """Checks the map against the model descriptions (fmpy ModelDescription per FMU name).

    driven: (fmu, input) pairs a scenario sets during the run. Raises MapError at the first fault;
    returns the warnings (unit mismatches), also issued as UnitMismatchWarning."""
    variables = {name: {v.name: v for v in md.modelVariables} for name, md in descriptions.items()}
    fed, notes = _check_connections(cmap, variables)
    for note in notes:
        warnings.warn(note, UnitMismatchWarning, stacklevel=2)
    _check_fmu_entries(cmap, variables, fed, driven)
    if cmap.order is not None and sorted(cmap.order) != sorted(cmap.fmus):
        raise MapError(f"coupling.order: must list every FMU once: {sorted(cmap.fmus)}, got {cmap.order}")
    return notes
