"""The module paths of srm-cosim 0.1 (one flat package), kept for one release.

`import srm_cosim.master` still works: a finder on sys.meta_path answers for each old path with a
module that forwards every attribute to the module's new home and warns (DeprecationWarning) once
per path. The two old modules whose names are now subpackages, `srm_cosim.drive` and
`srm_cosim.sweep`, forward from the subpackage itself (see their __init__). Only importlib is used
here, so no import statement ties this table to the modules it names.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings
from typing import Any

#: old module path -> new module path
MOVED: dict[str, str] = {
    f"srm_cosim.{old}": f"srm_cosim.{new}"
    for old, new in {
        "fmu": "fmi.fmu",
        "fmi_units": "fmi.units",
        "connections": "cosim.connections",
        "system": "cosim.system",
        "algorithm": "cosim.algorithm",
        "observer": "cosim.observer",
        "kernel": "cosim.kernel",
        "isolate": "cosim.isolate",
        "master": "cosim.master",
        "results": "cosim.results",
        "machine_data": "machine.data",
        "geometry": "machine.geometry",
        "machines": "machine.catalogue",
        "units": "machine.speed",
        "scenario": "drive.scenario",
        "drive_setup": "drive.setup",
        "metrics": "drive.metrics",
        "summary": "drive.summary",
        "options": "drive.options",
        "ssp": "interop.ssp",
        "drive_fmu": "interop.drive_fmu",
        "compare": "traces.compare",
        "compare_report": "traces.report",
        "reference_cases": "traces.cases",
        "reference": "traces.store",
        "verify": "traces.verify",
        "engine": "sweep.engine",
        "engine_upload": "sweep.upload",
        "engine_worker": "sweep.worker",
        "comparison": "paper.table",
        "study": "paper.study",
        "study_report": "paper.study_run",
        "plots": "report.drive",
        "sweep_plots": "report.sweep",
        "study_cli": "cli.study",
    }.items()
}


def warn_moved(old: str, new: str, stacklevel: int = 3) -> None:
    warnings.warn(
        f"{old} is now {new}; the old path is kept for one release (srm-cosim 0.2) and then removed",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


class _Forward(types.ModuleType):
    """An old module path: every attribute is the new module's."""

    def __init__(self, name: str, target: types.ModuleType) -> None:
        super().__init__(name, target.__doc__)
        self.__dict__["_target"] = target

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["_target"], name)

    def __dir__(self) -> list[str]:
        return dir(self.__dict__["_target"])


class MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        new = MOVED[spec.name]
        warn_moved(spec.name, new, stacklevel=4)
        return _Forward(spec.name, importlib.import_module(new))

    def exec_module(self, module: types.ModuleType) -> None:
        pass


def install() -> None:
    if not any(isinstance(f, MovedModules) for f in sys.meta_path):
        sys.meta_path.append(MovedModules())


def forward(package: str, old_module: str, name: str) -> Any:
    """An attribute of an old module whose path is now a subpackage (srm_cosim.drive,
    srm_cosim.sweep): taken from the module it moved to, with the deprecation warning."""
    target = importlib.import_module(old_module)
    try:
        value = getattr(target, name)
    except AttributeError:
        raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
    warn_moved(f"{package}.{name}", f"{old_module}.{name}", stacklevel=4)
    return value
