"""Running points: one point through drive.run_drive (execute), here or as the task of a Dask
worker (run_remote), on the worker's own copies of the FMUs (local_fmu) and the FMU instances
its thread keeps (worker_session). Imports no Dask: a worker unpickles run_remote from here."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from srm_cosim.cosim.master import Session, SimulationError
from srm_cosim.drive.run import DriveRun, run_drive
from srm_cosim.fmi.fmu import FmuCallError
from srm_cosim.sweep.points import Base, Outcome, Point, figures_of


def one_line(text: str) -> str:
    return " | ".join(line.strip() for line in text.splitlines() if line.strip())


def execute(
    base: Base, point: Point, paths: Mapping[str, Path] | None = None, session: Session | None = None
) -> Outcome:
    """Runs one point through run_drive; paths: the FMU files per map name on this machine
    (default: the map's own); session: FMU instances kept from the previous points (reset, not
    instantiated again; bit-identical results). An FMU failure, or a value the map or an FMU
    refuses, is a failed Outcome with the message, never an exception."""
    cmap = base.cmap
    if paths is not None:
        fmus = {name: dataclasses.replace(spec, path=Path(paths[name])) for name, spec in cmap.fmus.items()}
        cmap = dataclasses.replace(cmap, fmus=fmus)
    worker = f"{os.uname().nodename}:{os.getpid()}"
    start = time.perf_counter()
    try:
        run = run_drive(
            point.scenario,
            cmap=cmap,
            coupling=base.coupling,
            overrides=point.overrides,
            progress=False,
            allow_unit_mismatch=base.allow_unit_mismatch,
            apply_scenario=base.apply_scenario,
            window=base.window,
            session=session,
        )
    except SimulationError as exc:
        return Outcome.failed(one_line(str(exc)), time.perf_counter() - start, worker)
    except FmuCallError as exc:
        return Outcome.failed(exc.brief, time.perf_counter() - start, worker)
    except ValueError as exc:  # MapError, a window, a value the master refuses
        return Outcome.failed(one_line(str(exc)), time.perf_counter() - start, worker)
    except Exception as exc:  # anything else of this point: its row says what, the others go on
        return Outcome.failed(f"{type(exc).__name__}: {one_line(str(exc))}", time.perf_counter() - start, worker)
    outcome = Outcome("ok", run.figures_note or "", figures_of(run), time.perf_counter() - start, worker)
    if point.keep == "traces":
        outcome.traces = kept_traces(run, point.signals)
    elif point.keep == "run":
        outcome.run = run
    return outcome


def kept_traces(run: DriveRun, signals: Sequence[str]) -> dict[str, dict[str, np.ndarray]]:
    """The traces a point keeps, per FMU with their time: every recorded signal (the figures need
    them all), or only `signals` ("FMU.VAR") when it names some."""
    if not signals:
        return {name: run.result.of(name) for name in run.result.signals}
    wanted: dict[str, set[str]] = {}
    for signal in signals:
        fmu, _, variable = signal.partition(".")
        wanted.setdefault(fmu, set()).add(variable)
    return {
        name: {k: v for k, v in run.result.of(name).items() if k == "time" or k in wanted[name]}
        for name in run.result.signals
        if wanted.get(name)
    }


# ----------------------------------------------------------------------- on a Dask worker
_LOCAL_FMUS: dict[str, Path] = {}  # content hash -> this process's copy (one per worker process)


def local_fmu(digest: str, name: str, data: bytes | None, folder: Path | None = None) -> Path:
    """This process's copy of an FMU by content hash, written once (later calls return it)."""
    path = _LOCAL_FMUS.get(digest)
    if path is not None and path.is_file():
        return path
    if data is None:
        raise FileNotFoundError(f"FMU {name} ({digest[:12]}) was not uploaded to this worker")
    if hashlib.sha256(data).hexdigest() != digest:
        raise ValueError(f"FMU {name}: the bytes that arrived do not have the content hash {digest[:12]}")
    root = folder or Path(tempfile.gettempdir())
    target = root / f"srm-cosim-fmus-{os.getpid()}" / digest[:32] / name
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(".part")
    partial.write_bytes(data)
    os.replace(partial, target)  # whole or absent
    _LOCAL_FMUS[digest] = target
    return target


def run_remote(base: Base, points: Sequence[Point], fmu_hashes: Mapping[str, str]) -> list[Outcome]:
    """The task a Dask worker runs: a batch of points on this worker's copies of the FMUs
    (upload.FmuUpload wrote them)."""
    paths = {name: local_fmu(digest, name, None) for name, digest in fmu_hashes.items()}
    session = worker_session()
    return [execute(base, point, paths, session) for point in points]


_WORKER = threading.local()  # a Session per worker thread: FMU instances are not shared across threads


def worker_session() -> Session:
    """This worker thread's Session, kept for all the batches it runs (an FMU is instantiated once
    per worker, then reset for every point: bit-identical results, tests/test_kernel.py)."""
    session = getattr(_WORKER, "session", None)
    if session is None:
        session = _WORKER.session = Session()
    return session
