"""`make bench` rows for the reference traces: `srm-cosim verify` over every shipped case (in
process, set-up included), and one `compare` of a 1 s closed-loop trace (10,001 rows of every
plant output) against itself, strict and tube, reading both CSVs each time as the command does;
the best of a few runs."""

from __future__ import annotations

import tempfile
from pathlib import Path

from benchmarks.timing import BenchRow, best_of, timed
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.traces.compare import Options, compare_paths, write_options


def run() -> list[BenchRow]:
    with tempfile.TemporaryDirectory(prefix="srm_bench_compare_") as folder:
        work = Path(folder)
        run = run_drive(Scenario(stop_time=1.0), progress=False)
        run.result.write_csv(work / "result")
        reference = work / "reference" / "plant_ref.csv"
        reference.parent.mkdir()
        reference.write_bytes((work / "result" / "plant.csv").read_bytes())
        write_options(reference.with_suffix(".opt"), Options(strict=[("*", 1e-12, 1e-12)], tube=[("*", 2e-4, 0.01)]))
        rows_signals = len(run.result.time), len(run.result.signals["plant"])
        strict = best_of(timed(lambda: compare_paths(work / "result" / "plant.csv", reference, "strict")), 3)
        tube = best_of(timed(lambda: compare_paths(work / "result" / "plant.csv", reference, "tube")), 3)
    size = f"{rows_signals[0]} rows x {rows_signals[1]} signals"
    from srm_cosim.traces.verify import verify

    outcomes = verify()
    verified = best_of(timed(verify), 3)
    return [
        (f"verify, all {len(outcomes)} shipped cases on our FMUs, strict", verified, "s"),
        (f"compare, 1 s trace ({size}), strict, files read included", strict, "s"),
        (f"compare, 1 s trace ({size}), tube, files read included", tube, "s"),
    ]
