"""SSP 1.0 written: a connection map and its parameter sets as an .ssp archive (SystemStructure.ssd,
the FMUs under resources/, one .ssv per parameter set)."""

from __future__ import annotations

import zipfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription, ScalarVariable
from lxml import etree

from srm_cosim.cosim.connections import ConnectionMap, validate
from srm_cosim.fmi.fmu import coerce, model_description
from srm_cosim.fmi.kinds import require_co_simulation_2
from srm_cosim.interop.ssp_format import (
    FMU_TYPE,
    OMS,
    OMS_FIXED_STEP,
    OMS_TYPE,
    OSP,
    OSP_TYPE,
    SET_FOLDER,
    SSC,
    SSD,
    SSD_NAME,
    SSV,
    TYPES,
    ParameterSet,
    SspError,
    qualified,
)

# SSP 1.0 components are FMI 2.0 (and 1.0) FMUs: its connectors have no element of an FMI 3.0
# array, and a Model Exchange component would lose the map's solver (SSP 1.0 has no place for it)
SSP_WHY = "SSP 1.0 components are FMI 2.0; a Model Exchange member's solver has no place in SSP 1.0"
_FIXED_TIME = (1980, 1, 1, 0, 0, 0)  # zip entries: the same bytes from the same inputs
# OMSimulator hands its relativeTolerance to fmi2SetupExperiment; ours are fixed-step FMUs that
# ignore it. Its own default, written so that no FMU is told a tolerance of 0.
_OMS_RELATIVE_TOLERANCE = 1e-4


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # round-trips, and is an xs:double
    return str(value)


def _parameter_set_element(name: str, values: Iterable[tuple[str, ScalarVariable, Any]], description: str) -> Any:
    root = etree.Element(qualified(SSV, "ParameterSet"), nsmap={"ssv": SSV}, version="1.0", name=name)
    if description:
        root.set("description", description)
    parameters = etree.SubElement(root, qualified(SSV, "Parameters"))
    for label, var, value in values:
        parameter = etree.SubElement(parameters, qualified(SSV, "Parameter"), name=label)
        kind = "Integer" if var.type == "Enumeration" else var.type
        etree.SubElement(parameter, qualified(SSV, kind), value=_text(value))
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


def _connectors(component: Any, fmu: str, md: ModelDescription, connected: set[tuple[str, str]]) -> None:
    """A component's connectors: every output, and the inputs that are connected."""
    connectors = etree.SubElement(component, qualified(SSD, "Connectors"))
    for var in md.modelVariables:
        if var.type not in TYPES and var.type != "Enumeration":
            continue
        if var.causality == "output" or (var.causality == "input" and (fmu, var.name) in connected):
            connector = etree.SubElement(connectors, qualified(SSD, "Connector"), name=var.name, kind=var.causality)
            etree.SubElement(connector, qualified(SSC, "Integer" if var.type == "Enumeration" else var.type))


def accumulated_stop(start_time: float, stop_time: float, step_size: float) -> float:
    """The stop time on a clock that adds the step to its time: start + h + h + ... over the
    round((stop - start) / h) steps. OMSimulator's fixed-step master keeps such a clock and, when
    the sum falls short of stopTime, takes one more step to it: for 0.225 s at 1e-4 s a step of
    8.5e-15 s, which a sampled controller (h = Ts) refuses. A stopTime written as that sum ends its
    run on the last full step; a master that counts round((stop - start) / h) steps (ours) runs
    the same steps."""
    time = start_time
    for _ in range(int(round((stop_time - start_time) / step_size))):
        time += step_size
    return time


def _annotation(parent: Any, kind: str) -> Any:
    """An ssc:Annotation of `kind` in the element's ssd:Annotations (made when it has none)."""
    annotations = parent.find(qualified(SSD, "Annotations"))
    if annotations is None:
        annotations = etree.SubElement(parent, qualified(SSD, "Annotations"))
    annotation = etree.SubElement(annotations, qualified(SSC, "Annotation"))
    annotation.set("type", kind)
    return annotation


def _libcosim_annotation(experiment: Any, step_size: float) -> None:
    """libcosim's fixed step, in the DefaultExperiment: osp:Algorithm/osp:FixedStepAlgorithm."""
    algorithm = etree.SubElement(_annotation(experiment, OSP_TYPE), qualified(OSP, "Algorithm"))
    etree.SubElement(algorithm, qualified(OSP, "FixedStepAlgorithm"), baseStepSize=_text(float(step_size)))


def _omsimulator_annotation(system: Any, step_size: float) -> None:
    """OMSimulator's kind and step of the root system, in the System's own annotations:
    oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster. Without it OMSimulator cannot
    tell which kind of system to make ("[NewSystem] internal error"); the step it reads is stepSize."""
    wrapper = etree.SubElement(_annotation(system, OMS_TYPE), qualified(OMS, "Annotations"))
    information = etree.SubElement(wrapper, qualified(OMS, "SimulationInformation"))
    etree.SubElement(
        information,
        qualified(OMS, "FixedStepMaster"),
        description=OMS_FIXED_STEP,
        stepSize=_text(float(step_size)),
        relativeTolerance=_text(_OMS_RELATIVE_TOLERANCE),
    )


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
    experiment. SSP 1.0 has no step size: the fixed step is written in libcosim's annotation (on
    the DefaultExperiment) and in OMSimulator's (on the System), the same value in both."""
    resources = _resource_names(cmap)
    connected = {(c.target_fmu, c.target) for c in cmap.connections}
    bound_values = _checked(bound, descriptions)
    root = etree.Element(
        qualified(SSD, "SystemStructureDescription"),
        nsmap={"ssd": SSD, "ssc": SSC, "ssv": SSV, "osp": OSP, "oms": OMS},
        version="1.0",
        name=name,
    )
    system = etree.SubElement(root, qualified(SSD, "System"), name=name)
    system.set("description", f"{cmap.origin}: {len(cmap.fmus)} FMUs, {len(cmap.connections)} connections")
    elements = etree.SubElement(system, qualified(SSD, "Elements"))
    for fmu in cmap.fmus:
        component = etree.SubElement(
            elements, qualified(SSD, "Component"), name=fmu, type=FMU_TYPE, source=resources[fmu]
        )
        _connectors(component, fmu, descriptions[fmu], connected)
        own = [(var.name, var, value) for owner, var, value in bound_values if owner == fmu]
        if own:
            bindings = etree.SubElement(component, qualified(SSD, "ParameterBindings"))
            binding = etree.SubElement(bindings, qualified(SSD, "ParameterBinding"))
            values = etree.SubElement(binding, qualified(SSD, "ParameterValues"))
            values.append(_parameter_set_element(bound.name, own, bound.description))
    connections = etree.SubElement(system, qualified(SSD, "Connections"))
    for c in cmap.connections:
        etree.SubElement(
            connections,
            qualified(SSD, "Connection"),
            startElement=c.source_fmu,
            startConnector=c.source,
            endElement=c.target_fmu,
            endConnector=c.target,
        )
    _omsimulator_annotation(system, step_size)
    experiment = etree.SubElement(
        root,
        qualified(SSD, "DefaultExperiment"),
        startTime=_text(float(start_time)),
        stopTime=_text(accumulated_stop(float(start_time), float(stop_time), float(step_size))),
    )
    _libcosim_annotation(experiment, step_size)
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
    for name, spec in cmap.fmus.items():
        require_co_simulation_2(spec.path, descriptions[name], "export-ssp", SSP_WHY)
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
