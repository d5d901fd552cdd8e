"""The run engine of sweeps, of the table and of the study: a list of points in, one row per
point out.

A point (points.Point) is a Scenario with its FMU parameter overrides, run by drive.run_drive
on a Base (the connection map and the run options every point shares; execute.py). The engine
runs the points in this process (serial) or on Dask (cluster.py): a distributed.LocalCluster of
single-threaded worker processes, or the cluster of a scheduler address. The FMUs travel to the
workers as bytes (a worker plugin, upload.py, set up again on a worker that restarts) and are
written once per worker process under their content hash, so each worker extracts an FMU once
(fmu.unpacked), not once per run.

Every point's outcome can be kept in a PointCache (cache.py), keyed by a hash of the FMU files'
contents, the map, the run options and the point: a rerun reuses what is there. A point whose
FMU fails is a row with status "failed" and the FMU's message; it never stops the others."""

from __future__ import annotations

import hashlib
import math
import os
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from srm_cosim.cosim.master import Session
from srm_cosim.errors import UserError
from srm_cosim.sweep import _moved
from srm_cosim.sweep.cache import PointCache, base_identity, fmu_hashes, point_key
from srm_cosim.sweep.cluster import Cluster
from srm_cosim.sweep.execute import execute, one_line, run_remote
from srm_cosim.sweep.points import Base, Outcome, Point, Row
from srm_cosim.sweep.progress import progress_bar


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run of points: `rows` holds the points finished until then."""

    def __init__(self, rows: list[Row]):
        super().__init__("interrupted")
        self.rows = rows


@dataclass
class Stats:
    """How a run of points went: run now, taken from the cache, failed."""

    ran: int = 0
    reused: int = 0
    failed: int = 0


def batch_size(points: int, workers: int, per_worker: int = 4, largest: int = 8) -> int:
    """Points per Dask task: a short run costs about as much as the round trip to the scheduler
    for the next task, so short sweeps go in batches; at least `per_worker` tasks per worker
    keep the workers evenly busy, and at most `largest` points per task keep the progress fine
    and what a Ctrl-C or a lost worker throws away small."""
    return max(1, min(largest, math.ceil(points / (max(1, workers) * per_worker))))


class Engine:
    """Runs points serially in this process, or on Dask.

    scheduler   the address of a running Dask scheduler (else DASK_SCHEDULER_ADDRESS when
                `use_env`, else a LocalCluster)
    workers     local worker processes (default: one per core); one thread each
    serial      run in this process, one point after the other, no Dask
    client      a distributed.Client to use as it is (tests)
    batch       points per Dask task (default: batch_size's choice)
    say         where the engine tells what it starts (stderr by default)"""

    def __init__(
        self,
        *,
        scheduler: str | None = None,
        workers: int | None = None,
        serial: bool = False,
        client: Any = None,
        use_env: bool = True,
        progress: bool = True,
        say: Callable[[str], None] | None = None,
        batch: int | None = None,
    ):
        if scheduler is None and use_env and client is None and not serial:
            scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
        if serial and (scheduler or client is not None):
            raise UserError("a serial run takes no scheduler")
        if workers is not None and workers < 1:
            raise UserError(f"workers: expected a whole number >= 1, got {workers}")
        self.serial = serial
        self.progress = progress
        self.batch = batch
        self.say = say or (lambda text: print(f"srm-cosim: {text}", file=sys.stderr))
        self.cluster = Cluster(scheduler, workers, client, self.say)
        self.stats = Stats()

    # -------------------------------------------------------------- life cycle
    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def start(self) -> Any:
        """The Dask client, connecting or starting a LocalCluster on first use."""
        return self.cluster.start()

    def close(self) -> None:
        self.cluster.close()

    # -------------------------------------------------------------- running
    def run(
        self,
        base: Base,
        points: Sequence[Point],
        *,
        cache: PointCache | None = None,
        on_row: Callable[[Row], None] | None = None,
        desc: str = "sweep",
    ) -> list[Row]:
        """Every point's row, in the order of `points`; cached points are not run again.
        on_row: called with each row as it is finished (the cached ones first). Ctrl-C raises
        SweepInterrupted with the rows finished (and cached) until then."""
        hashes = fmu_hashes(base.cmap)
        identity = base_identity(base, hashes)
        keys = [point_key(identity, p) for p in points]
        stats = self.stats = Stats()
        rows = self._cached(points, keys, cache, on_row)
        todo = [i for i in range(len(points)) if i not in rows]
        if todo and not self.serial:
            self.start()  # before the progress bar: what it starts is said first
        bar = progress_bar(len(points), len(rows), desc, self.progress)
        bar.set_postfix(failed=stats.failed)

        def finished(i: int, outcome: Outcome) -> None:
            folder = cache.store(keys[i], outcome) if cache is not None else None
            rows[i] = Row(i, points[i].values, keys[i], outcome, traces_dir=folder)
            stats.ran += 1
            stats.failed += outcome.status != "ok"
            bar.update(1)
            bar.set_postfix(failed=stats.failed)
            if on_row:
                on_row(rows[i])

        try:
            if self.serial:
                with Session() as session:
                    for i in todo:
                        finished(i, execute(base, points[i], session=session))
            elif todo:
                for i, outcome in self._dask(base, points, todo, keys, hashes):
                    finished(i, outcome)
        except KeyboardInterrupt:
            bar.close()
            raise SweepInterrupted([rows[i] for i in sorted(rows)]) from None
        bar.close()
        return [rows[i] for i in range(len(points))]

    def _cached(
        self,
        points: Sequence[Point],
        keys: Sequence[str],
        cache: PointCache | None,
        on_row: Callable[[Row], None] | None,
    ) -> dict[int, Row]:
        """The rows of the points the cache has, by index (counted in self.stats)."""
        rows: dict[int, Row] = {}
        if cache is None:
            return rows
        for i, (point, key) in enumerate(zip(points, keys)):
            found = cache.load(key, point.keep)
            if found is None:
                continue
            folder = cache.traces(key) if point.keep == "traces" else None
            rows[i] = Row(i, point.values, key, found, cached=True, traces_dir=folder)
            self.stats.reused += 1
            self.stats.failed += found.status != "ok"
            if on_row:
                on_row(rows[i])
        return rows

    def _dask(
        self, base: Base, points: Sequence[Point], todo: Sequence[int], keys: Sequence[str], hashes: Mapping[str, str]
    ) -> Iterator[tuple[int, Outcome]]:
        from distributed import as_completed  # the optional, heavy dependency: only on a cluster

        client = self.start()
        self.cluster.upload(base.cmap, hashes)
        size = self.batch or batch_size(len(todo), self.cluster.worker_count())
        futures = {}
        for k in range(0, len(todo), size):
            batch = list(todo[k : k + size])
            digest = hashlib.sha256("".join(keys[i] for i in batch).encode()).hexdigest()[:16]
            key = f"srm-points-{'_'.join(map(str, batch))}-{digest}"
            futures[client.submit(run_remote, base, [points[i] for i in batch], hashes, key=key, pure=False)] = batch
        try:
            for future in as_completed(futures):
                batch = futures[future]
                try:
                    outcomes = future.result()
                except Exception as exc:  # the task itself failed: a worker that died too often, say
                    outcomes = [Outcome.failed(f"{type(exc).__name__}: {one_line(str(exc))}") for _ in batch]
                yield from zip(batch, outcomes)
        finally:
            pending = [f for f in futures if not f.done()]
            if pending:
                client.cancel(pending)


def __getattr__(name: str) -> Any:
    # srm_cosim.engine (0.1) is this module now (_compat.MOVED): its names that live elsewhere, kept for one release
    return _moved.forward("srm_cosim.engine", name)
