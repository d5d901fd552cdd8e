"""The one place an FMU becomes a member of a run, whatever made it: FMI 2.0 Co-Simulation
(fmu.py, what the native kernel steps), FMI 3.0 Co-Simulation (fmu3.py), Model Exchange of
either version (me.py, integrated by the master). Anything else is refused up front (kinds.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fmpy import platform_tuple

from srm_cosim.fmi.flat import FlatDescription
from srm_cosim.fmi.fmu import Fmu, model_description, unpacked
from srm_cosim.fmi.fmu3 import Fmu3
from srm_cosim.fmi.instance import Instance
from srm_cosim.fmi.kinds import MODEL_EXCHANGE, Kind, kind_of
from srm_cosim.fmi.me import ModelExchange2, ModelExchange3, Solver


def member_kind(path: str | Path, solver: Solver | None = None) -> Kind:
    """What the master runs the FMU as (kinds.kind_of); raises UnsupportedFmu in one line."""
    return kind_of(path, model_description(path), solver=solver is not None)


def open_fmu(
    path: str | Path, instance_name: str = "instance", *, solver: Solver | None = None, **options: Any
) -> Instance:
    """An instantiated member: `solver` for a Model Exchange FMU (default: CVODE, when the FMU
    has no Co-Simulation interface); options as Fmu takes them (logging_on, ...)."""
    path = Path(path)
    md = model_description(path)
    kind = kind_of(path, md, solver=solver is not None)
    if kind.version == "2.0":
        if kind.interface == MODEL_EXCHANGE:
            return ModelExchange2(path, instance_name, solver or Solver(given=False), **options)
        return Fmu(path, instance_name, **options)
    assert isinstance(md, FlatDescription)
    unzipdir = unpacked(path, platform_tuple)  # FMI 3.0 names its binaries' folders <arch>-<os>
    if kind.interface == MODEL_EXCHANGE:
        return ModelExchange3(path, instance_name, md, kind, unzipdir, solver or Solver(given=False), **options)
    return Fmu3(path, instance_name, md, kind, unzipdir, **options)
