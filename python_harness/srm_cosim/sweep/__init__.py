"""Sweeps: a spec of operating points and parameters, run on the engine (points in, rows out),
serially or on Dask, with a cache of finished points.

    spec.py       the spec (docs/sweep.md) and its checks; values.py: what its values mean
    run.py        run_sweep: a spec on the engine, its table written; a SweepResult back
    table.py      the table on disk (CSV, Parquet)
    engine.py     Engine: points in, rows out; serially or on Dask
    points.py     Base, Point, Outcome, Row: the engine's data; FIGURES, figures_of
    execute.py    one point through run_drive, here or on a Dask worker
    cache.py      the cache keys and PointCache, the finished points on disk
    cluster.py    the Dask client: a scheduler's or a LocalCluster; upload.py, worker.py: on its workers
    progress.py   the progress bar

The plots of a sweep are report.sweep's (plot_sweep_result): computations return data."""

from __future__ import annotations

from typing import Any

from srm_cosim.sweep import _moved
from srm_cosim.sweep.cache import PointCache
from srm_cosim.sweep.engine import Engine
from srm_cosim.sweep.points import FIGURES, Base, Point, Row
from srm_cosim.sweep.run import SweepResult, SweepStopped, run_sweep
from srm_cosim.sweep.spec import SweepSpec, load_spec, spec_from_dict
from srm_cosim.sweep.values import SpecError

__all__ = [
    "FIGURES",
    "Base",
    "Engine",
    "Point",
    "PointCache",
    "Row",
    "SpecError",
    "SweepResult",
    "SweepSpec",
    "SweepStopped",
    "load_spec",
    "run_sweep",
    "spec_from_dict",
]


def __getattr__(name: str) -> Any:
    # srm_cosim.sweep was a module until 0.1: its other names live in the modules above now (kept for one release)
    return _moved.forward(__name__, name)
