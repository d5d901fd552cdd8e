"""srm-cosim: FMI co-simulation of a switched reluctance motor drive (FMUs + Python harness).

The public API, importable from here (each name loads its subpackage on first use):

    run_drive, DriveRun         srm_cosim.drive.run: a drive scenario on the master
    Scenario, Profile           srm_cosim.drive.scenario: what a run does
    Master, Session             srm_cosim.cosim.master: the co-simulation master, kept instances
    load_map                    srm_cosim.cosim.connections: a connection map from TOML
    compare_traces              srm_cosim.traces.compare: a result against a reference trace
    run_sweep                   srm_cosim.sweep: a sweep spec on the engine
    SrmCosimError, UserError    srm_cosim.errors: the exceptions' base, and bad input

The subpackages, bottom to top (a module imports only from layers below its own; `make lint`
checks it): fmi; cosim | machine; drive; interop | traces; sweep; paper; report; cli.
"""

from __future__ import annotations

import importlib
from typing import Any

from srm_cosim import _compat

__version__ = "0.1.0"

_PUBLIC = {
    "run_drive": "srm_cosim.drive.run",
    "DriveRun": "srm_cosim.drive.run",
    "Scenario": "srm_cosim.drive.scenario",
    "Profile": "srm_cosim.drive.scenario",
    "Master": "srm_cosim.cosim.master",
    "Session": "srm_cosim.cosim.master",
    "load_map": "srm_cosim.cosim.connections",
    "compare_traces": "srm_cosim.traces.compare",
    "run_sweep": "srm_cosim.sweep",
    "SrmCosimError": "srm_cosim.errors",
    "UserError": "srm_cosim.errors",
}

__all__ = sorted(_PUBLIC)

_compat.install()


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'srm_cosim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_PUBLIC])
