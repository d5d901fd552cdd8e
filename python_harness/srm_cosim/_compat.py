"""The module paths of srm-cosim 0.1 (one flat package), kept for one release.

`import srm_cosim.master` still works: a finder on sys.meta_path answers for each old path with a
module that forwards every attribute to the module's new home and warns (DeprecationWarning) once
per path. The two old modules whose names are now subpackages, `srm_cosim.drive` and
`srm_cosim.sweep`, forward from the subpackage itself (see their __init__). Only importlib is used
here, so no import statement ties this table to the modules it names.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import sys
import types
import warnings
from typing import Any

#: old module path -> the new modules its names are in now (searched in this order)
MOVED: dict[str, tuple[str, ...]] = {
    f"srm_cosim.{old}": tuple(f"srm_cosim.{module}" for module in new.split())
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
        "options": "drive.options cli.common",
        "ssp": "interop.ssp interop.ssp_format interop.ssp_write interop.ssp_read",
        "drive_fmu": "interop.drive_fmu",
        "compare": "traces.compare",
        "compare_report": "traces.formats report.traces",
        "reference_cases": "traces.cases",
        "reference": "traces.store traces.run traces.update",
        "verify": "traces.verify",
        "engine": "sweep.engine",
        "engine_upload": "sweep.upload",
        "engine_worker": "sweep.worker",
        "comparison": "paper.table drive.operating_point cli.table report.table",
        "study": "paper.study paper.bound paper.search",
        "study_report": "paper.study_run report.study_figures report.study_findings report.study_markdown",
        "plots": "report.drive",
        "sweep_plots": "report.sweep",
        "study_cli": "cli.study",
    }.items()
}

#: names that changed as well as their module: old module path -> {old name: new name}
RENAMED: dict[str, dict[str, str]] = {
    "srm_cosim.reference": {"ReferenceError": "ReferenceCaseError"},  # it shadowed the builtin
    "srm_cosim.study": {"Point": "StudyPoint", "Cache": "RunCache"},  # the sweep's are Point and PointCache
    "srm_cosim.drive_setup": {"Feed": "InputSource"},  # cosim.system.Feed is the wiring's
}


def warn_moved(old: str, new: str, stacklevel: int = 3) -> None:
    warnings.warn(
        f"{old} is now {new}; the old path is kept for one release (srm-cosim 0.2) and then removed",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


class _Forward(types.ModuleType):
    """An old module path: every attribute is that of the first of its new modules that has it."""

    def __init__(self, name: str, targets: list[types.ModuleType]) -> None:
        super().__init__(name, targets[0].__doc__)
        self.__dict__["_targets"] = targets

    def __getattr__(self, name: str) -> Any:
        name = RENAMED.get(self.__name__, {}).get(name, name)
        for target in self.__dict__["_targets"]:
            if hasattr(target, name):
                return getattr(target, name)
        raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")

    def __dir__(self) -> list[str]:
        return sorted({n for target in self.__dict__["_targets"] for n in dir(target)})


class MovedModules:
    """The finder and loader of the old paths (the import system's protocols; not importlib.abc's
    classes, whose import loads importlib.resources: 10 ms at every start)."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)  # type: ignore[arg-type]  # a Loader by protocol

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        new = MOVED[spec.name]
        warn_moved(spec.name, " and ".join(new), stacklevel=4)
        return _Forward(spec.name, [importlib.import_module(module) for module in new])

    def exec_module(self, module: types.ModuleType) -> None:
        pass


def install() -> None:
    if not any(isinstance(f, MovedModules) for f in sys.meta_path):
        sys.meta_path.append(MovedModules())


def forward(package: str, old_modules: tuple[str, ...], name: str) -> Any:
    """An attribute of an old module whose path is now a subpackage (srm_cosim.drive,
    srm_cosim.sweep): taken from the first module it moved to that has it, with the deprecation
    warning. A submodule's name is left to the import system (nothing is imported for it here)."""
    if name.startswith("__") or importlib.util.find_spec(f"{package}.{name}") is not None:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    for old_module in old_modules:
        target = importlib.import_module(old_module)
        if hasattr(target, name):
            warn_moved(f"{package}.{name}", f"{old_module}.{name}", stacklevel=4)
            return getattr(target, name)
    raise AttributeError(f"module {package!r} has no attribute {name!r}")
