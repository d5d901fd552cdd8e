"""Wall-time benchmarks of the real FMUs for `make bench`: the default scenario (DPTC, 400 rpm,
5 N.m) per simulated second, and the full comparison table."""

from __future__ import annotations

from benchmarks.timing import BenchRow, best_of, timed
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.paper.table import run_all


def wall_time(stop_time: float, repeats: int = 5) -> float:
    """The best wall time [s] of the default scenario run for stop_time, set-up included."""
    return best_of(timed(lambda: run_drive(Scenario(stop_time=stop_time), progress=False)), repeats)


def run() -> list[BenchRow]:
    setup, one, five = wall_time(0.01), wall_time(1.0), wall_time(5.0)
    per_second = (five - setup) / 4.99
    table = timed(lambda: run_all(progress=False))()
    return [
        ("default scenario (DPTC 400 rpm 5 N.m), 1 s simulated, wall time incl. set-up", one, "s"),
        ("  = faster than real time by", 1.0 / one, "x"),
        ("  of which set-up (instantiate, load tables, initialize; a 10 ms run)", setup, "s"),
        ("  steady state, wall time per simulated second (5 s run less set-up)", per_second, "s"),
        ("  = faster than real time by", 1.0 / per_second, "x"),
        ("full table, 4 methods x 3 speeds, 12 electrical periods each", table, "s"),
    ]
