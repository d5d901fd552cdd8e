"""Sweep engine benchmarks for `make bench`: the throughput of a 48-point sweep of 0.2 s runs
(4 methods x 4 speeds x 3 loads) on a local Dask cluster of 1 and of 2 worker processes, the
ratio, and the engine's cost per point against a plain loop of run_drive calls.

Each cluster is started and warmed up (every worker has run a point, so the FMUs are uploaded
and extracted and the modules imported) before the timed sweeps; the start-up is reported on
its own. Every figure is the best of three. The machine's load average is printed with the
figures: on a shared machine the ratio is only as good as the free cores.

    python -m benchmarks.sweep     these rows only (about half a minute)"""

from __future__ import annotations

import os
import time
from functools import partial

from benchmarks.timing import BenchRow, best_of, timed
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Profile, Scenario, default_map
from srm_cosim.sweep import Base, Engine, Point

STOP_TIME = 0.2
REPEATS = 3  # best of: the other processes of a shared machine only ever slow a run down


def sweep_points() -> list[Point]:
    return [
        Point(
            Scenario(method=m, speed=Profile.constant(s), load=Profile.constant(q), stop_time=STOP_TIME),
            values={"method": m, "speed": s, "load": q},
        )
        for m in (1, 2, 3, 4)
        for s in (400.0, 600.0, 800.0, 1000.0)
        for q in (2.0, 5.0, 8.0)
    ]


def plain_loop(points: list[Point]) -> float:
    t0 = time.perf_counter()
    for point in points:
        run_drive(point.scenario, progress=False)
    return time.perf_counter() - t0


def on_cluster(base: Base, points: list[Point], workers: int, repeats: int = REPEATS) -> tuple[float, float, float]:
    """On a fresh local cluster: start-up and warm-up, the best of `repeats` timed sweeps, and
    in that sweep the workers' time outside the points' own runs per point (workers x wall time
    less the points' wall times: the engine's cost as the workers see it), all in seconds."""
    t0 = time.perf_counter()
    best, idle = float("inf"), float("nan")
    with Engine(workers=workers, progress=False, use_env=False, say=lambda _: None) as engine:
        engine.run(base, points[:workers])  # every worker runs one point first
        started = time.perf_counter() - t0
        for _ in range(repeats):
            t1 = time.perf_counter()
            rows = engine.run(base, points)
            wall = time.perf_counter() - t1
            if wall < best:
                best = wall
                idle = (workers * wall - sum(row.outcome.wall_s for row in rows)) / len(rows)
            if not all(row.status == "ok" for row in rows):
                failed = next(r for r in rows if r.status != "ok")
                raise RuntimeError(f"bench sweep: a point failed: {failed.outcome.message}")
    return started, best, idle


def run() -> list[BenchRow]:
    points = sweep_points()
    base = Base(default_map())
    plain_loop(points[:4])  # warm: the FMUs extracted, the modules imported
    plain = best_of(partial(plain_loop, points), REPEATS)
    with Engine(serial=True, progress=False) as engine:
        serial = best_of(timed(lambda: engine.run(base, points)), REPEATS)
    start1, one, idle1 = on_cluster(base, points, 1)
    start2, two, idle2 = on_cluster(base, points, 2)
    n = len(points)
    load = os.getloadavg()
    return [
        (f"sweep: plain loop of run_drive, {n} points of {STOP_TIME:g} s", n / plain, "points/s"),
        ("sweep: serial engine (no Dask), engine cost per point", (serial - plain) / n * 1e3, "ms"),
        ("sweep: local cluster, 1 worker", n / one, "points/s"),
        ("sweep:   engine cost per point against the plain loop", (one - plain) / n * 1e3, "ms"),
        ("sweep:   worker time outside the points' runs, per point", idle1 * 1e3, "ms"),
        ("sweep: local cluster, 2 workers", n / two, "points/s"),
        ("sweep:   worker time outside the points' runs, per point", idle2 * 1e3, "ms"),
        ("sweep:   2 workers / 1 worker (goal >= 1.8 on 2 free cores)", one / two, "x"),
        ("sweep:   2 workers / plain loop", plain / two, "x"),
        ("sweep: local cluster start-up and warm-up, 1 / 2 workers", start1, f"s / {start2:.3f} s"),
        ("sweep: load average while measured (1 min), cores", load[0], f"/ {os.cpu_count()} cores"),
    ]


if __name__ == "__main__":
    for name, value, unit in run():
        print(f"{name:70s} {value:10.3f} {unit}")
