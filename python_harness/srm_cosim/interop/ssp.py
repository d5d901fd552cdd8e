"""SSP 1.0 both ways: writes a connection map and its parameter sets as an .ssp archive
(SystemStructure.ssd, the FMUs under resources/, one .ssv per parameter set), and reads an .ssp
back into a ConnectionMap with its start values for the master to run (docs/interop.md)."""

from __future__ import annotations

import hashlib
import io
import tempfile
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.model_description import ModelDescription, ScalarVariable
from lxml import etree

from srm_cosim.cosim.connections import Connection, ConnectionMap, FmuSpec, MapError, validate
from srm_cosim.drive.operating_point import LOAD, table_scenario
from srm_cosim.drive.run import machine_geometry, run_length, scenario_settings
from srm_cosim.drive.scenario import METHODS, Profile, Scenario
from srm_cosim.fmi.fmu import coerce, model_description
from srm_cosim.machine.speed import RAD_PER_S_PER_RPM

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_TYPE = "com.opensimulationplatform"  # libcosim reads its fixed step from this annotation
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSD_NAME = "SystemStructure.ssd"
SET_FOLDER = "resources/parameters"
TYPES = ("Real", "Integer", "Boolean", "String")
METHOD_KEYS = {number: key for key, number in METHODS.items()}
_FIXED_TIME = (1980, 1, 1, 0, 0, 0)  # zip entries: the same bytes from the same inputs


class SspError(MapError):
    """An SSP that cannot be written or run; the message names the archive and the entry."""


@dataclass
class ParameterSet:
    """Start values per FMU (component) name: parameters and the constant inputs."""

    name: str
    values: dict[str, dict[str, Any]]
    description: str = ""


@dataclass
class SspSystem:
    """What an .ssp holds for the master: the map (FMUs extracted from the archive, their
    parameters and constant inputs from the parameter bindings), the default experiment, and the
    parameter sets the archive offers as .ssv files."""

    cmap: ConnectionMap
    start_time: float
    stop_time: float | None
    step_size: float | None
    parameter_sets: list[str]
    applied: str | None  # the name of the parameter set applied over the SSD's bindings
    values: dict[str, dict[str, Any]] = field(default_factory=dict)  # every start value, per FMU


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


# ---------------------------------------------------------------------------------- writing
def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # round-trips, and is an xs:double
    return str(value)


def _parameter_set_element(name: str, values: Iterable[tuple[str, ScalarVariable, Any]], description: str) -> Any:
    root = etree.Element(_q(SSV, "ParameterSet"), nsmap={"ssv": SSV}, version="1.0", name=name)
    if description:
        root.set("description", description)
    parameters = etree.SubElement(root, _q(SSV, "Parameters"))
    for label, var, value in values:
        parameter = etree.SubElement(parameters, _q(SSV, "Parameter"), name=label)
        kind = "Integer" if var.type == "Enumeration" else var.type
        etree.SubElement(parameter, _q(SSV, kind), value=_text(value))
    return root


def _checked(pset: ParameterSet, descriptions: Mapping[str, ModelDescription]) -> list[tuple[str, ScalarVariable, Any]]:
    """(fmu, variable, typed value) of every value of a set, each a parameter or input of its FMU."""
    out = []
    for fmu, values in pset.values.items():
        if fmu not in descriptions:
            raise SspError(f"parameter set '{pset.name}': no FMU named '{fmu}' in the map")
        variables = {v.name: v for v in descriptions[fmu].modelVariables}
        for name, value in values.items():
            var = variables.get(name)
            if var is None or var.causality not in ("parameter", "input"):
                raise SspError(f"parameter set '{pset.name}': {fmu}.{name} is not a parameter or input of {fmu}")
            try:
                out.append((fmu, var, coerce(var, value, fmu)))
            except ValueError as exc:
                raise SspError(f"parameter set '{pset.name}': {exc}") from None
    return out


def _xml(root: Any) -> bytes:
    return bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True))


def _resource_names(cmap: ConnectionMap) -> dict[str, str]:
    """The archive path of each FMU: resources/<file name>, the component name first when two
    different files share a name."""
    names: dict[str, str] = {}
    taken: dict[str, Path] = {}
    for name, spec in cmap.fmus.items():
        entry = f"resources/{spec.path.name}"
        if entry in taken and taken[entry].resolve() != spec.path.resolve():
            entry = f"resources/{name}_{spec.path.name}"
        taken[entry] = spec.path
        names[name] = entry
    return names


def system_description(
    cmap: ConnectionMap,
    descriptions: Mapping[str, ModelDescription],
    bound: ParameterSet,
    *,
    start_time: float,
    stop_time: float,
    step_size: float,
    name: str = "drive",
) -> bytes:
    """SystemStructure.ssd: one Component per FMU with its connected inputs and every output as
    connectors, the bound set inline at each component, the connections, and the default
    experiment (its fixed step in libcosim's annotation: SSP 1.0 has no step size)."""
    resources = _resource_names(cmap)
    connected = {(c.target_fmu, c.target) for c in cmap.connections}
    bound_values = _checked(bound, descriptions)
    root = etree.Element(
        _q(SSD, "SystemStructureDescription"),
        nsmap={"ssd": SSD, "ssc": SSC, "ssv": SSV, "osp": OSP},
        version="1.0",
        name=name,
    )
    system = etree.SubElement(root, _q(SSD, "System"), name=name)
    system.set("description", f"{cmap.origin}: {len(cmap.fmus)} FMUs, {len(cmap.connections)} connections")
    elements = etree.SubElement(system, _q(SSD, "Elements"))
    for fmu in cmap.fmus:
        component = etree.SubElement(elements, _q(SSD, "Component"), name=fmu, type=FMU_TYPE, source=resources[fmu])
        connectors = etree.SubElement(component, _q(SSD, "Connectors"))
        for var in descriptions[fmu].modelVariables:
            if var.type not in TYPES and var.type != "Enumeration":
                continue
            if var.causality == "output" or (var.causality == "input" and (fmu, var.name) in connected):
                connector = etree.SubElement(connectors, _q(SSD, "Connector"), name=var.name, kind=var.causality)
                etree.SubElement(connector, _q(SSC, "Integer" if var.type == "Enumeration" else var.type))
        own = [(var.name, var, value) for owner, var, value in bound_values if owner == fmu]
        if own:
            bindings = etree.SubElement(component, _q(SSD, "ParameterBindings"))
            binding = etree.SubElement(bindings, _q(SSD, "ParameterBinding"))
            values = etree.SubElement(binding, _q(SSD, "ParameterValues"))
            values.append(_parameter_set_element(bound.name, own, bound.description))
    connections = etree.SubElement(system, _q(SSD, "Connections"))
    for c in cmap.connections:
        etree.SubElement(
            connections,
            _q(SSD, "Connection"),
            startElement=c.source_fmu,
            startConnector=c.source,
            endElement=c.target_fmu,
            endConnector=c.target,
        )
    experiment = etree.SubElement(
        root, _q(SSD, "DefaultExperiment"), startTime=_text(float(start_time)), stopTime=_text(float(stop_time))
    )
    annotation = etree.SubElement(etree.SubElement(experiment, _q(SSD, "Annotations")), _q(SSC, "Annotation"))
    annotation.set("type", OSP_TYPE)
    algorithm = etree.SubElement(annotation, _q(OSP, "Algorithm"))
    etree.SubElement(algorithm, _q(OSP, "FixedStepAlgorithm"), baseStepSize=_text(float(step_size)))
    return _xml(root)


def export_ssp(
    path: str | Path,
    cmap: ConnectionMap,
    sets: Sequence[ParameterSet],
    *,
    bound: str | None = None,
    stop_time: float,
    step_size: float | None = None,
    start_time: float = 0.0,
) -> Path:
    """Writes the map as an .ssp: SystemStructure.ssd binding the set `bound` (default: the
    first) at each component, the FMUs under resources/, and every set as a system-level .ssv
    (names `<fmu>.<variable>`) under resources/parameters/. The map is validated first, with the
    sets' inputs as the values of the inputs it leaves open."""
    path = Path(path)
    if not sets:
        raise SspError("export: no parameter set to write")
    chosen = next((s for s in sets if s.name == (bound or sets[0].name)), None)
    if chosen is None:
        raise SspError(f"export: no parameter set named '{bound}' (sets: {', '.join(s.name for s in sets)})")
    for name, spec in cmap.fmus.items():
        if not spec.path.is_file():
            raise SspError(f"fmus.{name}.path: FMU '{spec.path}' does not exist")
    descriptions = {name: model_description(spec.path) for name, spec in cmap.fmus.items()}
    checked = {s.name: _checked(s, descriptions) for s in sets}
    for pset in sets:
        given = {(fmu, var.name) for fmu, var, _ in checked[pset.name] if var.causality == "input"}
        validate(cmap, descriptions, given)
    step = step_size or cmap.step_size or 1e-4
    entries: list[tuple[str, bytes]] = [
        (
            SSD_NAME,
            system_description(cmap, descriptions, chosen, start_time=start_time, stop_time=stop_time, step_size=step),
        ),
    ]
    for fmu, entry in sorted(
        {(str(cmap.fmus[n].path), e) for n, e in _resource_names(cmap).items()}, key=lambda x: x[1]
    ):
        entries.append((entry, Path(fmu).read_bytes()))
    for pset in sets:
        values = [(f"{fmu}.{var.name}", var, value) for fmu, var, value in checked[pset.name]]
        entries.append(
            (f"{SET_FOLDER}/{pset.name}.ssv", _xml(_parameter_set_element(pset.name, values, pset.description)))
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for entry, data in entries:
            info = zipfile.ZipInfo(entry, _FIXED_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
    return path


# ---------------------------------------------------------------------------------- reading
_EXTRACTED: dict[tuple[str, int, int], Path] = {}


def _extracted(path: Path, archive: zipfile.ZipFile, members: Iterable[str]) -> Path:
    """The folder the archive's FMUs are extracted to, once per process and file version."""
    stat = path.stat()
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
    folder = _EXTRACTED.get(key)
    if folder is None:
        digest = hashlib.sha1(repr(key).encode()).hexdigest()[:12]
        folder = _EXTRACTED[key] = Path(tempfile.mkdtemp(prefix=f"srm_cosim_ssp_{digest}_"))
    for member in members:
        if not (folder / member).is_file():
            archive.extract(member, folder)
    return folder


def _ssd_experiment(data: bytes) -> tuple[float, float | None, float | None]:
    """startTime, stopTime and libcosim's fixed step of the DefaultExperiment (None when absent)."""
    root = etree.parse(io.BytesIO(data)).getroot()
    experiment = root.find(_q(SSD, "DefaultExperiment"))
    if experiment is None:
        return 0.0, None, None
    stop = experiment.get("stopTime")
    step = experiment.find(f".//{_q(OSP, 'FixedStepAlgorithm')}")
    return (
        float(experiment.get("startTime", 0.0)),
        float(stop) if stop is not None else None,
        float(step.get("baseStepSize")) if step is not None and step.get("baseStepSize") else None,
    )


def _first_line(exc: BaseException) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return " ".join(lines[:2]) if lines else type(exc).__name__


def _apply(
    origin: str,
    set_label: str,
    target: dict[str, dict[str, Any]],
    fmu: str,
    name: str,
    text: Any,
    variables: Mapping[str, Mapping[str, ScalarVariable]],
) -> None:
    if fmu not in variables:
        raise SspError(f"{origin}: parameter set '{set_label}': {fmu}.{name}: no component named '{fmu}'")
    var = variables[fmu].get(name)
    if var is None:
        raise SspError(f"{origin}: parameter set '{set_label}': {fmu} has no variable '{name}'")
    if var.causality not in ("parameter", "input"):
        raise SspError(
            f"{origin}: parameter set '{set_label}': {fmu}.{name} has causality '{var.causality}'; "
            "only parameters and inputs take start values"
        )
    try:
        target[fmu][name] = coerce(var, text, fmu)
    except ValueError as exc:
        raise SspError(f"{origin}: parameter set '{set_label}': {exc}") from None


def read_ssp(path: str | Path, parameter_set: str | None = None) -> SspSystem:
    """An .ssp as a map for the master. The start values are the SSD's bindings (component
    level, then system level, which takes precedence, as SSP 1.0 orders them), then the named
    set's .ssv from the archive over them. Each fault is one SspError naming the archive and
    the entry: a missing FMU, a connection to an undeclared connector, a value that is not of
    its variable's type, a name no FMU has."""
    from fmpy.ssp.ssd import Component, read_ssd, read_ssv

    path = Path(path)
    origin = str(path)
    if not path.is_file():
        raise SspError(f"SSP '{path}' does not exist")
    if not zipfile.is_zipfile(path):
        raise SspError(f"SSP '{path}' is not a zip archive (expected an .ssp file)")
    with zipfile.ZipFile(path) as archive:
        members = set(archive.namelist())
        if SSD_NAME not in members:
            raise SspError(f"{origin}: no {SSD_NAME} in the archive")
        try:
            ssd = read_ssd(str(path), validate=True)
        except Exception as exc:  # fmpy raises plain Exceptions, lxml its own, zipfile KeyError
            raise SspError(f"{origin}: {SSD_NAME}: {_first_line(exc)}") from None
        system = ssd.system
        components = {}
        for element in system.elements:
            if not isinstance(element, Component):
                raise SspError(f"{origin}: element '{element.name}' is not a component; only flat systems of FMUs run")
            if element.type not in (None, FMU_TYPE):
                raise SspError(f"{origin}: component '{element.name}' is of type '{element.type}', not an FMU")
            if element.source not in members:
                raise SspError(
                    f"{origin}: component '{element.name}': its FMU '{element.source}' is not in the archive"
                )
            components[element.name] = element
        folder = _extracted(path, archive, sorted({c.source for c in components.values()}))
        experiment = _ssd_experiment(archive.read(SSD_NAME))
        offered = {}
        for member in sorted(members):
            if member.endswith(".ssv"):
                try:
                    offered[read_ssv(str(path), resource=member, validate=True).name] = member
                except Exception as exc:
                    raise SspError(f"{origin}: {member}: {_first_line(exc)}") from None

    descriptions = {name: model_description(folder / c.source) for name, c in components.items()}
    variables = {name: {v.name: v for v in md.modelVariables} for name, md in descriptions.items()}
    connections = []
    for c in system.connections:
        label = f"{c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}"
        for element, connector in ((c.startElement, c.startConnector), (c.endElement, c.endConnector)):
            if element is None:
                raise SspError(f"{origin}: connection {label}: system connectors are not supported, connect FMUs")
            if element not in components:
                raise SspError(f"{origin}: connection {label}: no component named '{element}'")
            if connector not in {k.name for k in components[element].connectors}:
                raise SspError(
                    f"{origin}: connection {label}: component '{element}' declares no connector '{connector}'"
                )
        if getattr(c, "linearTransformation", None) is not None:
            raise SspError(f"{origin}: connection {label}: linear transformations are not supported")
        connections.append(Connection(c.startElement, c.startConnector, c.endElement, c.endConnector))

    values: dict[str, dict[str, Any]] = {name: {} for name in components}
    for name, component in components.items():
        for binding in component.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    _apply(origin, pset.name, values, name, p.name, p.value, variables)
    sets = [pset for binding in system.parameterBindings for pset in binding.parameterValues]
    if parameter_set is not None:
        if parameter_set not in offered:
            raise SspError(
                f"--parameter-set {parameter_set}: {origin} has no parameter set of that name "
                f"(sets: {', '.join(sorted(offered)) or 'none'})"
            )
        sets.append(read_ssv(str(path), resource=offered[parameter_set], validate=False))
    for pset in sets:
        for p in pset.parameters:
            fmu, _, name = p.name.partition(".")
            _apply(origin, pset.name, values, fmu, name, p.value, variables)

    connected = {(c.target_fmu, c.target) for c in connections}
    fmus = {}
    for name, component in components.items():
        parameters, inputs = {}, {}
        for var in descriptions[name].modelVariables:
            if var.causality == "input" and (name, var.name) not in connected and var.name not in values[name]:
                if var.start is not None:  # SSP: an unconnected input without a value keeps its start value
                    values[name][var.name] = coerce(var, var.start, name)
        for key, value in values[name].items():
            if variables[name][key].causality == "parameter":
                parameters[key] = value
            else:
                inputs[key] = value
        fmus[name] = FmuSpec(name, folder / component.source, parameters, inputs)
    start, stop, step = experiment
    cmap = ConnectionMap(fmus, connections, coupling="jacobi", step_size=step, origin=origin)
    return SspSystem(cmap, start, stop, step, sorted(offered), parameter_set, values)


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
