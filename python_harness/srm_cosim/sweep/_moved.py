"""Where the names of two 0.1 modules live now: srm_cosim.sweep (one module then: the spec, its
run and its table) and srm_cosim.engine (the engine, its data, cache and cluster). They are
forwarded, with a DeprecationWarning, for one release: from the subpackage (sweep/__init__) and
from sweep.engine, which _compat.MOVED makes srm_cosim.engine. The names the subpackage exports
itself (run_sweep, Engine, ...) and those sweep.engine still imports need no entry. Only
importlib is used here, so no import statement ties this table to the modules it names."""

from __future__ import annotations

import importlib
from typing import Any

from srm_cosim import _compat


def _at(module: str, *names: str) -> dict[str, str]:
    return {name: f"{module}.{name}" for name in names}


#: old module -> old name -> "module.name" under srm_cosim.sweep
MOVED: dict[str, dict[str, str]] = {
    "srm_cosim.sweep": {
        **_at("values", "RANGE_KEYS", "SCENARIO_FIELDS", "FIELD_OPTIONS", "axis_values"),
        **_at("spec", "PLOT_KINDS", "BASE_RUN_KEYS", "SSP_FIELDS", "Axis", "PlotSpec"),
        **_at("run", "describe"),
        **_at("table", "write_table"),
        **_at("engine", "Stats", "SweepInterrupted"),
        "Cache": "cache.PointCache",
    },
    "srm_cosim.engine": {
        **_at("points", "FIGURES", "FIGURE_UNITS", "figures_of"),
        **_at("execute", "local_fmu", "worker_session"),
        **_at("cache", "CACHE_VERSION", "file_hash"),
        **_at("cluster", "SchedulerError", "dashboard_available"),
        "Cache": "cache.PointCache",
    },
}


def forward(old_module: str, name: str) -> Any:
    """`old_module.name` (srm-cosim 0.1) from where it lives now, with the deprecation warning."""
    new = MOVED[old_module].get(name)
    if new is None:
        raise AttributeError(f"module {old_module!r} has no attribute {name!r}")
    module, _, new_name = f"srm_cosim.sweep.{new}".rpartition(".")
    value = getattr(importlib.import_module(module), new_name)
    _compat.warn_moved(f"{old_module}.{name}", f"{module}.{new_name}", stacklevel=4)
    return value
