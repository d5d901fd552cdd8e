"""What the SSP reader and writer share: the namespaces and names of SSP 1.0, the parameter set and
the system read back, and the error."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from srm_cosim.cosim.connections import ConnectionMap, MapError

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"


SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"


SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"


OSP_TYPE = "com.opensimulationplatform"  # libcosim reads its fixed step from this annotation


# OMSimulator takes the root system's kind and its step from its own annotation on the System
# (docs/interop.md). Its importer (pugixml) matches qualified names as written, so the prefixes
# ssd, ssc and oms are part of what it reads, and only the first ssc:Annotation of the System's
# ssd:Annotations is looked at: ours is the only one there.
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"


OMS_TYPE = "org.openmodelica"


OMS_FIXED_STEP = "oms-ma"  # OMSimulator's fixed-step master of a weakly coupled (co-simulation) system


FMU_TYPE = "application/x-fmu-sharedlibrary"


SSD_NAME = "SystemStructure.ssd"


SET_FOLDER = "resources/parameters"


TYPES = ("Real", "Integer", "Boolean", "String")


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


def qualified(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"
