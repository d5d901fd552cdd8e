"""Which FMUs the master runs, and as what: FMI 2.0 and 3.0, Co-Simulation or Model Exchange.

An FMU that offers both interfaces runs as Co-Simulation, unless its map entry names a solver
(the master then integrates its Model Exchange interface). Anything else (FMI 1.0, Scheduled
Execution only, a description that declares no interface) is refused up front, in one line that
names the FMU, its version and kind, and what is supported."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fmpy.model_description import ModelDescription

from srm_cosim.errors import UserError

VERSIONS = ("2.0", "3.0")
CO_SIMULATION, MODEL_EXCHANGE = "Co-Simulation", "Model Exchange"
SUPPORTED = "FMI 2.0 or 3.0, Co-Simulation or Model Exchange"


class UnsupportedFmu(UserError):
    """An FMU of a version or kind the master does not run."""


@dataclass(frozen=True)
class Kind:
    version: str  # "2.0" or "3.0" (a 3.0.x release counts as 3.0)
    interface: str  # CO_SIMULATION or MODEL_EXCHANGE: what the master runs
    offered: tuple[str, ...]  # every interface the FMU offers

    @property
    def label(self) -> str:
        return f"FMI {self.version} {self.interface}"

    @property
    def native_cs2(self) -> bool:
        """An FMI 2.0 Co-Simulation member: what the native kernel and the isolation notes step."""
        return self.version == "2.0" and self.interface == CO_SIMULATION


def offered(md: ModelDescription) -> tuple[str, ...]:
    kinds = []
    if md.coSimulation is not None:
        kinds.append(CO_SIMULATION)
    if md.modelExchange is not None:
        kinds.append(MODEL_EXCHANGE)
    if getattr(md, "scheduledExecution", None) is not None:
        kinds.append("Scheduled Execution")
    return tuple(kinds)


def describe(md: ModelDescription) -> str:
    """'FMI 3.0 Co-Simulation and Model Exchange', 'FMI 1.0 Model Exchange', ..."""
    kinds = offered(md)
    return f"FMI {md.fmiVersion} {' and '.join(kinds) if kinds else '(no interface declared)'}"


def kind_of(path: str | Path, md: ModelDescription, *, solver: bool = False) -> Kind:
    """What the master runs this FMU as; `solver`: its map entry names a solver (Model Exchange
    wanted). Raises UnsupportedFmu in one line otherwise."""
    raw = str(md.fmiVersion or "")
    version = "3.0" if raw.startswith("3.") else raw
    kinds = offered(md)
    if version not in VERSIONS:
        raise UnsupportedFmu(f"FMU '{path}' is {describe(md)}: the master runs {SUPPORTED}")
    if solver:
        if MODEL_EXCHANGE not in kinds:
            raise UnsupportedFmu(
                f"FMU '{path}' is {describe(md)}: a solver applies to Model Exchange FMUs only; "
                "remove `solver` from its map entry"
            )
        return Kind(version, MODEL_EXCHANGE, kinds)
    for interface in (CO_SIMULATION, MODEL_EXCHANGE):
        if interface in kinds:
            return Kind(version, interface, kinds)
    raise UnsupportedFmu(f"FMU '{path}' is {describe(md)}: the master runs {SUPPORTED}")


def require_co_simulation_2(path: str | Path, md: ModelDescription, what: str, why: str) -> None:
    """For what takes FMI 2.0 Co-Simulation FMUs only (export-ssp, export-fmu): UnsupportedFmu in
    one line naming the FMU, its version and kind, and why."""
    if str(md.fmiVersion) != "2.0" or md.coSimulation is None:
        raise UnsupportedFmu(f"FMU '{path}' is {describe(md)}: {what} takes FMI 2.0 Co-Simulation FMUs only ({why})")
