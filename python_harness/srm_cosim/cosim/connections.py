"""The connection map: which FMUs take part, their parameters and constant inputs, and which
output feeds which input. Read from TOML or JSON, and validated against every model description
before anything runs: each fault is one MapError naming the map entry. Validation also settles
each connection's units (fmi_units.py): the conversions the master applies, and the notes.

    [fmus.plant]
    path = "dist/SRMPlant.fmu"            # relative to the map file's folder, or absolute
    parameters = { speed_mode = 1 }
    inputs = { T_load = 0.0 }             # constant input values
    solver = { name = "cvode", rtol = 1e-6 }   # a Model Exchange FMU: how the master integrates it

    [connections]                         # output = input, or output = [inputs]
    "plant.i[1]" = "controller.i[1]"

    [coupling]                            # optional
    mode = "jacobi"                       # or "gauss-seidel"
    order = ["controller", "plant"]       # Gauss-Seidel order
    step_size = 1e-4

    [roles]                               # optional: which FMU is the drive's plant, which its
    plant = "plant"                       # controller (default: the FMUs named so, if any)
    controller = "controller"

What a map may name: any FMU, by an absolute path or one relative to the map's folder ('..'
included), and any file in a parameter such as machine_data; a map is the user's own file and is
trusted like the command line. What comes from an archive is not: an SSP's references stay inside
it (interop/ssp_read.py), and every archive is checked before it is unpacked (fmi/archive.py).
A map file itself must be UTF-8 TOML or JSON of at most MAX_MAP_BYTES, with tables where tables
belong; anything else is one MapError naming the file and the entry.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription, ScalarVariable

from srm_cosim.cosim.limits import Limits, limits_from
from srm_cosim.errors import UserError
from srm_cosim.fmi.solver import Solver, parse_solver
from srm_cosim.fmi.units import Linear, declared_unit, judge, unit_table

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

COUPLINGS = ("jacobi", "gauss-seidel")
MAX_MAP_BYTES = 16 << 20  # a map of a thousand FMUs is well under 1 MB
ROLES = ("plant", "controller")  # the parts of a drive the harness reads figures and settings from


class MapError(UserError):
    """A connection map that cannot run; the message names the entry."""


@dataclass
class FmuSpec:
    name: str
    path: Path
    parameters: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, float] = field(default_factory=dict)
    solver: Solver | None = None  # how the master integrates a Model Exchange FMU (fmi/solver.py)
    origin: str | None = None  # where the FMU comes from when `path` is an extraction (an SSP's member)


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
    roles: dict[str, str] = field(default_factory=dict)  # role -> FMU name, as declared in [roles]
    preset: str | None = None  # a drive preset's name (srm_cosim.drive.presets), applied by the drive layer
    limits: Limits = field(default_factory=Limits)  # what a misbehaving FMU is allowed (limits.py)

    def fmu_of(self, role: str) -> str | None:
        """The FMU that plays a role (ROLES): the one [roles] names, else the FMU named like the
        role (so maps written before [roles] keep working), else None."""
        declared = self.roles.get(role)
        if declared is not None:
            return declared
        return role if role in self.fmus else None

    def role_of(self, fmu: str) -> str | None:
        """The role an FMU plays, or None."""
        return next((role for role in ROLES if self.fmu_of(role) == fmu), None)


def check_roles(cmap: ConnectionMap) -> None:
    """Each declared role is one of ROLES and names an FMU of the map; no FMU plays two roles."""
    for role, fmu in cmap.roles.items():
        if role not in ROLES:
            raise MapError(f"roles.{role}: unknown role; expected {' or '.join(ROLES)}")
        if not isinstance(fmu, str):
            raise MapError(f"roles.{role}: expected the name of an FMU of the map, got {fmu!r}")
        if fmu not in cmap.fmus:
            raise MapError(
                f"roles.{role} = {json.dumps(fmu)}: no FMU named '{fmu}' in the map "
                f"(FMUs: {', '.join(sorted(cmap.fmus))})"
            )
    plant, controller = (cmap.fmu_of(role) for role in ROLES)
    if plant is not None and plant == controller:
        raise MapError(
            f"roles: '{plant}' cannot be both the plant and the controller; declare both in [roles] "
            "(plant = ..., controller = ...)"
        )


def _split(entry: str, label: str) -> tuple[str, str]:
    if not isinstance(entry, str) or "." not in entry:
        raise MapError(f"connections: {label}: expected '<fmu>.<variable>', got {entry!r}")
    fmu, var = entry.split(".", 1)
    return fmu, var


def _solver(entry: Any, label: str) -> Solver | None:
    if entry is None:
        return None
    try:
        return parse_solver(entry, label)
    except UserError as exc:
        raise MapError(str(exc)) from None


def _table(value: Any, label: str) -> dict[str, Any]:
    """A section or entry that must be a table (None: empty)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise MapError(f"{label}: expected a table, got {value!r:.60}")
    return value


def _fmu_path(value: Any, name: str, base_dir: Path) -> Path:
    """An FMU's path as the map gives it: absolute, or relative to the map's folder."""
    if not isinstance(value, str) or not value or "\0" in value:
        raise MapError(
            f'fmus.{name}.path: expected the path of an .fmu file, e.g. path = "dist/SRMPlant.fmu", got {value!r:.60}'
        )
    path = Path(value)
    return path if path.is_absolute() else base_dir / path


def map_from_dict(data: dict[str, Any], *, base_dir: Path = Path("."), origin: str = "<map>") -> ConnectionMap:
    """Builds a map from parsed TOML/JSON; relative FMU paths are taken from base_dir."""
    data = _table(data, origin)
    unknown = set(data) - {"fmus", "connections", "coupling", "roles", "preset"}
    if unknown:
        raise MapError(
            f"{origin}: unknown section(s) {sorted(unknown)}; expected fmus, connections, coupling, roles, preset"
        )
    preset = data.get("preset")
    if preset is not None and not isinstance(preset, str):
        raise MapError(f'preset: expected the name of a drive preset, e.g. preset = "bench", got {preset!r}')
    fmus: dict[str, FmuSpec] = {}
    for name, spec in _table(data.get("fmus"), "fmus").items():
        if "." in name:
            raise MapError(f"fmus.{name}: an FMU name may not contain '.'")
        if not isinstance(spec, dict) or "path" not in spec:
            raise MapError(f"fmus.{name}: expected a table with 'path' (and optional parameters, inputs)")
        extra = set(spec) - {"path", "parameters", "inputs", "solver"}
        if extra:
            raise MapError(f"fmus.{name}: unknown key(s) {sorted(extra)}; expected path, parameters, inputs, solver")
        fmus[name] = FmuSpec(
            name,
            _fmu_path(spec["path"], name, base_dir),
            dict(_table(spec.get("parameters"), f"fmus.{name}.parameters")),
            dict(_table(spec.get("inputs"), f"fmus.{name}.inputs")),
            _solver(spec.get("solver"), f"fmus.{name}.solver"),
        )
    if not fmus:
        raise MapError(f"{origin}: the map names no FMU ([fmus.<name>] with a path)")
    connections = []
    for source, targets in _table(data.get("connections"), "connections").items():
        for target in targets if isinstance(targets, list) else [targets]:
            label = f'"{source}" = "{target}"'
            sf, sv = _split(source, label)
            tf, tv = _split(target, label)
            connections.append(Connection(sf, sv, tf, tv))
    coupling = _table(data.get("coupling"), "coupling")
    mode = coupling.get("mode")
    if mode is not None and mode not in COUPLINGS:
        raise MapError(f"coupling.mode: expected one of {COUPLINGS}, got {mode!r}")
    step = coupling.get("step_size")
    if step is not None and not (isinstance(step, (int, float)) and step > 0):
        raise MapError(f"coupling.step_size: expected a positive number of seconds, got {step!r}")
    roles = data.get("roles") or {}
    if not isinstance(roles, dict):
        raise MapError(f'roles: expected a table of role = FMU name, e.g. plant = "motor", got {roles!r}')
    limits = limits_from(coupling, "coupling")
    cmap = ConnectionMap(fmus, connections, mode, coupling.get("order"), step, origin, dict(roles), preset, limits)
    check_roles(cmap)
    return cmap


def load_map(path: str | Path) -> ConnectionMap:
    """Reads a TOML (.toml) or JSON (.json) connection map."""
    path = Path(path)
    if not path.is_file():
        raise MapError(f"connection map '{path}' does not exist")
    language = "JSON" if path.suffix.lower() == ".json" else "TOML"
    if path.stat().st_size > MAX_MAP_BYTES:
        raise MapError(
            f"{path}: {path.stat().st_size / (1 << 20):.1f} MB; expected a connection map of at most "
            f"{MAX_MAP_BYTES >> 20} MB"
        )
    try:
        text = path.read_bytes().decode("utf-8")
        data = json.loads(text) if language == "JSON" else tomllib.loads(text)
    except UnicodeDecodeError as exc:
        raise MapError(f"{path}: byte {exc.start} is not UTF-8 text; expected a {language} connection map") from None
    except RecursionError:
        raise MapError(f"{path}: nested too deeply to read; expected a {language} connection map") from None
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise MapError(f"{path}: not valid {language}: {exc}") from None
    return map_from_dict(data, base_dir=path.parent, origin=str(path))


Variables = Mapping[str, Mapping[str, ScalarVariable]]


def _lookup(variables: Variables, fmu: str, var: str, label: str) -> ScalarVariable:
    if fmu not in variables:
        raise MapError(f"{label}: no FMU named '{fmu}' in the map (FMUs: {', '.join(sorted(variables))})")
    if var not in variables[fmu]:
        raise MapError(f"{label}: {fmu} has no variable '{var}'")
    return variables[fmu][var]


@dataclass
class Checked:
    """What validate found besides faults: the run's notes, and the connections whose values the
    master converts on the way (their units differ only in factor or offset)."""

    notes: list[str] = field(default_factory=list)
    conversions: dict[Connection, Linear] = field(default_factory=dict)


def _check_connections(
    cmap: ConnectionMap, descriptions: Mapping[str, ModelDescription], variables: Variables, allow_unit_mismatch: bool
) -> tuple[dict[tuple[str, str], str], Checked]:
    """Each connection joins a Real output to a Real input of another FMU, each input fed once, in
    units that agree. Returns who feeds each connected input, and the notes and conversions."""
    checked = Checked()
    fed: dict[tuple[str, str], str] = {}
    units = {name: unit_table(md) for name, md in descriptions.items()}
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
        verdict = judge(
            declared_unit(c.source_fmu, units[c.source_fmu], src), declared_unit(c.target_fmu, units[c.target_fmu], dst)
        )
        if verdict.mismatch and not allow_unit_mismatch:
            raise MapError(
                f"connections: {c.label}: {verdict.mismatch}; allow_unit_mismatch "
                "(srm-cosim run --allow-unit-mismatch) passes the value as it is"
            )
        if verdict.mismatch:
            checked.notes.append(f"connections: {c.label}: {verdict.mismatch}; passed as it is (allow_unit_mismatch)")
        if verdict.note:
            checked.notes.append(f"connections: {c.label}: {verdict.note}")
        if verdict.conversion:
            checked.conversions[c] = verdict.conversion
    return fed, checked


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
    cmap: ConnectionMap,
    descriptions: Mapping[str, ModelDescription],
    driven: Collection[tuple[str, str]] = frozenset(),
    *,
    allow_unit_mismatch: bool = False,
) -> Checked:
    """Checks the map against the model descriptions (fmpy ModelDescription per FMU name).

    driven: (fmu, input) pairs a scenario sets during the run. allow_unit_mismatch: a connection
    whose units differ in dimension or cannot be checked runs unconverted, with a note, instead
    of being refused. Raises MapError at the first fault; returns the notes and conversions."""
    check_roles(cmap)  # a map built in Python has not been through map_from_dict
    variables = {name: {v.name: v for v in md.modelVariables} for name, md in descriptions.items()}
    fed, checked = _check_connections(cmap, descriptions, variables, allow_unit_mismatch)
    _check_fmu_entries(cmap, variables, fed, driven)
    if cmap.order is not None and sorted(cmap.order) != sorted(cmap.fmus):
        raise MapError(f"coupling.order: must list every FMU once: {sorted(cmap.fmus)}, got {cmap.order}")
    return checked
