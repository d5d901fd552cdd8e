"""How the benchmarks measure and what they report: a row of `make bench`, the best and the median
of repeated measurements, a call's wall time as a measurement, and instructions counted by
callgrind."""

from __future__ import annotations

import statistics
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

# one row of `make bench`: what is measured, the value, and its unit (with any second value after it)
BenchRow = tuple[str, float, str]


def timed(fn: Callable[[], object]) -> Callable[[], float]:
    """fn as a measurement: the wall time [s] of a call of it."""

    def measure() -> float:
        clock = time.perf_counter()
        fn()
        return time.perf_counter() - clock

    return measure


def best_of(measure: Callable[[], float], repeats: int = 5) -> float:
    """The least of `repeats` measurements: the other processes of a shared machine only ever slow
    a run down."""
    return min(measure() for _ in range(repeats))


def median_of(measure: Callable[[], float], repeats: int = 5) -> float:
    """The median of `repeats` measurements."""
    return statistics.median(measure() for _ in range(repeats))


def instructions_in_do_step(command: list[str], work: Path) -> tuple[int, str]:
    """Runs a bench driver under valgrind's callgrind, counting only the instructions inside
    fmi2DoStep (repeatable where wall time on a shared machine is not): the count and what the
    driver printed."""
    out = work / "callgrind.out"
    cmd = ["valgrind", "--tool=callgrind", "--toggle-collect=fmi2DoStep", f"--callgrind-out-file={out}", *command]
    result = subprocess.run(cmd, capture_output=True, text=True, check=True)
    totals = [line for line in out.read_text().splitlines() if line.startswith(("summary:", "totals:"))]
    return int(totals[-1].split()[1]), result.stdout
