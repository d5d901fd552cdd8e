"""SSP 1.0 read: an .ssp archive back into a ConnectionMap with its start values for the master."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription, ScalarVariable
from fmpy.ssp.ssd import Component, read_ssd, read_ssv
from lxml import etree

from srm_cosim.cosim.connections import Connection, ConnectionMap, FmuSpec
from srm_cosim.errors import UserError
from srm_cosim.fmi.archive import check_archive, check_xml, safe_root
from srm_cosim.fmi.cache import cached_members, temporary_extraction
from srm_cosim.fmi.fmu import coerce, model_description
from srm_cosim.interop.ssp_format import FMU_TYPE, OMS, OSP, SSD, SSD_NAME, SspError, SspSystem, qualified

# ---------------------------------------------------------------------------------- reading
_EXTRACTED: dict[tuple[str, int, int], Path] = {}
XML_MEMBERS = (".ssd", ".ssv", ".ssm", ".ssb")  # the SSP files fmpy parses (a binding's source among them)
FILE_PARAMETERS = ("machine_data",)  # our FMUs' parameters that name a file: an SSP may not set them


def _extracted(path: Path, members: Iterable[str]) -> Path:
    """The folder the archive's FMUs are extracted to: an entry of the extraction cache keyed by
    the archive's content (fmi/cache.py: bounded, shared between processes), else (the cache off
    or not writable) a temporary folder removed when the process exits; once per process and
    file version."""
    stat = path.stat()
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
    folder = _EXTRACTED.get(key)
    wanted = sorted(set(members))
    if folder is None or not all((folder / m).is_file() for m in wanted):
        try:
            entry = cached_members(path, wanted, "ssp")
        except OSError:
            entry = None
        folder = _EXTRACTED[key] = entry or temporary_extraction(path, include=set(wanted).__contains__, kind="SSP")
    return folder


def _step_attribute(root: Any, path: str, attribute: str) -> float | None:
    element = root.find(path)
    text = element.get(attribute) if element is not None else None
    return float(text) if text else None


def _ssd_experiment(origin: str, data: bytes) -> tuple[float, float | None, float | None]:
    """startTime, stopTime and the fixed step of the DefaultExperiment (None when absent). The
    step is libcosim's (osp:FixedStepAlgorithm baseStepSize) or OMSimulator's (the root system's
    oms:FixedStepMaster stepSize); an archive that gives both must give the same one."""
    root = etree.parse(io.BytesIO(data)).getroot()
    osp = _step_attribute(root, f".//{qualified(OSP, 'FixedStepAlgorithm')}", "baseStepSize")
    system = f"{qualified(SSD, 'System')}/{qualified(SSD, 'Annotations')}"
    oms = _step_attribute(root, f"{system}//{qualified(OMS, 'FixedStepMaster')}", "stepSize")
    if osp is not None and oms is not None and osp != oms:
        raise SspError(
            f"{origin}: {SSD_NAME}: the libcosim step (osp:FixedStepAlgorithm baseStepSize {osp!r}) differs "
            f"from the OMSimulator step (oms:FixedStepMaster stepSize {oms!r})"
        )
    step = osp if osp is not None else oms
    experiment = root.find(qualified(SSD, "DefaultExperiment"))
    if experiment is None:
        return 0.0, None, step
    stop = experiment.get("stopTime")
    return float(experiment.get("startTime", 0.0)), float(stop) if stop is not None else None, step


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
    if name in FILE_PARAMETERS and str(text).strip():
        raise SspError(
            f"{origin}: parameter set '{set_label}': {fmu}.{name} = {str(text)!r}: an SSP may not name a file "
            f'outside the archive; expected "" (the FMU\'s own data), or give it with --set {fmu}.{name}=PATH'
        )
    if var.causality not in ("parameter", "input"):
        raise SspError(
            f"{origin}: parameter set '{set_label}': {fmu}.{name} has causality '{var.causality}'; "
            "only parameters and inputs take start values"
        )
    try:
        target[fmu][name] = coerce(var, text, fmu)
    except ValueError as exc:
        raise SspError(f"{origin}: parameter set '{set_label}': {exc}") from None


@dataclass
class _Archive:
    """What read_ssp takes from the archive before it closes it."""

    system: Any  # fmpy.ssp.ssd.System
    components: dict[str, Any]  # name -> fmpy.ssp.ssd.Component
    folder: Path  # where the FMUs are extracted
    experiment: tuple[float, float | None, float | None]
    offered: dict[str, str]  # parameter set name -> its .ssv member
    path: Path  # the archive, for where an FMU comes from in the output ("drive.ssp:resources/X.fmu")


def _components(origin: str, system: Any, members: set[str]) -> dict[str, Any]:
    components = {}
    for element in system.elements:
        if not isinstance(element, Component):
            raise SspError(f"{origin}: element '{element.name}' is not a component; only flat systems of FMUs run")
        if element.type not in (None, FMU_TYPE):
            raise SspError(f"{origin}: component '{element.name}' is of type '{element.type}', not an FMU")
        if element.source not in members:
            raise SspError(f"{origin}: component '{element.name}': its FMU '{element.source}' is not in the archive")
        components[element.name] = element
    return components


def _check_references(origin: str, root: Any, members: set[str]) -> None:
    """Every file the SSD names (a parameter binding's .ssv, a mapping, a signal dictionary) is an
    entry of the archive: an SSP's references stay inside it (a component's FMU: _components)."""
    if root is None:
        return  # not well-formed: read_ssd says so
    for element in root.iter():
        source = element.get("source")
        if source is None or element.tag == qualified(SSD, "Component") or source in members:
            continue
        name = element.get("name")
        label = etree.QName(element).localname + (f" '{name}'" if name else "")
        raise SspError(
            f"{origin}: {SSD_NAME}: {label} names '{source}', which is not an entry of the archive; "
            "expected a reference inside the SSP"
        )


def _open(path: Path) -> _Archive:
    origin = str(path)
    if not path.is_file():
        raise SspError(f"SSP '{path}' does not exist")
    if not zipfile.is_zipfile(path):
        raise SspError(f"SSP '{path}' is not a zip archive (expected an .ssp file)")
    check_archive(path, "SSP")  # before any entry is read or extracted
    with zipfile.ZipFile(path) as archive:
        members = set(archive.namelist())
        if SSD_NAME not in members:
            raise SspError(f"{origin}: no {SSD_NAME} in the archive")
        for member in sorted(m for m in members if m.endswith(XML_MEMBERS) and m != SSD_NAME):
            check_xml(archive.read(member), f"{origin}: {member}")  # before fmpy parses it with lxml's defaults
        _check_references(origin, safe_root(archive.read(SSD_NAME), f"{origin}: {SSD_NAME}"), members)
        try:
            ssd = read_ssd(str(path), validate=True)
        except Exception as exc:  # fmpy raises plain Exceptions, lxml its own, zipfile KeyError
            raise SspError(f"{origin}: {SSD_NAME}: {_first_line(exc)}") from None
        components = _components(origin, ssd.system, members)
        folder = _extracted(path, sorted({c.source for c in components.values()}))
        experiment = _ssd_experiment(origin, archive.read(SSD_NAME))
        offered = {}
        for member in sorted(m for m in members if m.endswith(".ssv")):
            try:
                offered[read_ssv(str(path), resource=member, validate=True).name] = member
            except Exception as exc:
                raise SspError(f"{origin}: {member}: {_first_line(exc)}") from None
    return _Archive(ssd.system, components, folder, experiment, offered, path)


def _connections(origin: str, ssp: _Archive) -> list[Connection]:
    connections = []
    for c in ssp.system.connections:
        label = f"{c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector}"
        for element, connector in ((c.startElement, c.startConnector), (c.endElement, c.endConnector)):
            if element is None:
                raise SspError(f"{origin}: connection {label}: system connectors are not supported, connect FMUs")
            if element not in ssp.components:
                raise SspError(f"{origin}: connection {label}: no component named '{element}'")
            if connector not in {k.name for k in ssp.components[element].connectors}:
                raise SspError(
                    f"{origin}: connection {label}: component '{element}' declares no connector '{connector}'"
                )
        if getattr(c, "linearTransformation", None) is not None:
            raise SspError(f"{origin}: connection {label}: linear transformations are not supported")
        connections.append(Connection(c.startElement, c.startConnector, c.endElement, c.endConnector))
    return connections


def _bound_values(
    path: Path, ssp: _Archive, parameter_set: str | None, variables: Mapping[str, Mapping[str, ScalarVariable]]
) -> dict[str, dict[str, Any]]:
    """The start values: the components' bindings, then the system's, then the named set's .ssv."""
    origin = str(path)
    values: dict[str, dict[str, Any]] = {name: {} for name in ssp.components}
    for name, component in ssp.components.items():
        for binding in component.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    _apply(origin, pset.name, values, name, p.name, p.value, variables)
    sets = [pset for binding in ssp.system.parameterBindings for pset in binding.parameterValues]
    if parameter_set is not None:
        if parameter_set not in ssp.offered:
            raise SspError(
                f"--parameter-set {parameter_set}: {origin} has no parameter set of that name "
                f"(sets: {', '.join(sorted(ssp.offered)) or 'none'})"
            )
        sets.append(read_ssv(str(path), resource=ssp.offered[parameter_set], validate=False))
    for pset in sets:
        for p in pset.parameters:
            fmu, _, name = p.name.partition(".")
            _apply(origin, pset.name, values, fmu, name, p.value, variables)
    return values


def _fmu_specs(
    ssp: _Archive,
    descriptions: Mapping[str, ModelDescription],
    connections: Sequence[Connection],
    values: dict[str, dict[str, Any]],
) -> dict[str, FmuSpec]:
    """Each component as an FMU of the map, its start values split into parameters and inputs."""
    connected = {(c.target_fmu, c.target) for c in connections}
    fmus = {}
    for name, component in ssp.components.items():
        causality = {v.name: v.causality for v in descriptions[name].modelVariables}
        for var in descriptions[name].modelVariables:
            if var.causality == "input" and (name, var.name) not in connected and var.name not in values[name]:
                if var.start is not None:  # SSP: an unconnected input without a value keeps its start value
                    values[name][var.name] = coerce(var, var.start, name)
        parameters = {k: v for k, v in values[name].items() if causality[k] == "parameter"}
        inputs = {k: v for k, v in values[name].items() if causality[k] != "parameter"}
        origin = f"{ssp.path}:{component.source}"  # the extraction's folder is not where it comes from
        fmus[name] = FmuSpec(name, ssp.folder / component.source, parameters, inputs, origin=origin)
    return fmus


def _member_description(ssp: _Archive, member: str) -> ModelDescription:
    """A member FMU's model description (the FMU checked as any other, fmi/archive.py); a refusal
    names the member in the archive ("drive.ssp:resources/X.fmu"), not its extraction's folder."""
    extracted = ssp.folder / member
    try:
        return model_description(extracted)
    except UserError as exc:
        raise SspError(str(exc).replace(str(extracted), f"{ssp.path}:{member}")) from None


def read_ssp(path: str | Path, parameter_set: str | None = None) -> SspSystem:
    """An .ssp as a map for the master. The start values are the SSD's bindings (component
    level, then system level, which takes precedence, as SSP 1.0 orders them), then the named
    set's .ssv from the archive over them. Each fault is one SspError naming the archive and
    the entry: a missing FMU, a connection to an undeclared connector, a value that is not of
    its variable's type, a name no FMU has."""
    path = Path(path)
    ssp = _open(path)
    descriptions = {name: _member_description(ssp, c.source) for name, c in ssp.components.items()}
    variables = {name: {v.name: v for v in md.modelVariables} for name, md in descriptions.items()}
    connections = _connections(str(path), ssp)
    values = _bound_values(path, ssp, parameter_set, variables)
    fmus = _fmu_specs(ssp, descriptions, connections, values)
    start, stop, step = ssp.experiment
    cmap = ConnectionMap(fmus, connections, coupling="jacobi", step_size=step, origin=str(path))
    return SspSystem(cmap, start, stop, step, sorted(ssp.offered), parameter_set, values)
