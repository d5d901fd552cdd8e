"""Wall-time benchmarks of the real FMUs for `make bench`: the default scenario (DPTC, 400 rpm,
5 N.m) per simulated second, and the full comparison table."""
from __future__ import annotations

import time

from .comparison import run_all
from .drive import run_drive
from .scenario import Scenario

Row = tuple[str, float, str]


def run() -> list[Row]:
    scenario = Scenario(stop_time=1.0)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        run_drive(scenario, progress=False)
        best = min(best, time.perf_counter() - t0)
    t0 = time.perf_counter()
    run_all(progress=False)
    table = time.perf_counter() - t0
    return [("default scenario (DPTC 400 rpm 5 N.m), wall time per simulated second", best, "s"),
            ("  = faster than real time by", 1.0 / best, "x"),
            ("full table, 4 methods x 3 speeds, 12 electrical periods each", table, "s")]
