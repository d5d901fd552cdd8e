"""Sweeps: the spec, the engine (points in, rows out), its cache and the Dask cluster."""

from __future__ import annotations

from typing import Any

from srm_cosim import _compat


def __getattr__(name: str) -> Any:
    # srm_cosim.sweep was a module until 0.1: its names are srm_cosim.sweep.spec's now (kept for one release)
    return _compat.forward(__name__, ("srm_cosim.sweep.spec",), name)
