"""`make bench`: cost figures of the FMUs and the harness, printed as a table.

Plant: SRMPlant's fmi2DoStep per 100 us step, timed one by one in a small C driver that loads
the FMU's library with dlopen (no Python in the timed path), median over many steps."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from fmpy import extract

from benchmarks.build import compile_driver
from benchmarks.timing import BenchRow, instructions_in_do_step

ROOT = Path(__file__).resolve().parents[1]


def plant_step_cost(steps: int = 50000) -> list[BenchRow]:
    fmu = ROOT / "dist" / "SRMPlant.fmu"
    gen_dir = ROOT / "build" / "release" / "SRMPlant" / "gen"
    work = Path(tempfile.mkdtemp(prefix="srm_bench_"))
    try:
        unzipdir = Path(extract(str(fmu), unzipdir=str(work / "fmu")))
        driver = compile_driver("plant_bench", work / "plant_bench", gen_dir)
        library = unzipdir / "binaries" / "linux64" / "SRMPlant.so"
        resources = (unzipdir / "resources").as_uri()
        result = subprocess.run(
            [str(driver), str(library), resources, str(steps)], capture_output=True, text=True, check=True
        )
        median, p10, p90, conducting = map(float, result.stdout.split())
        rows = [
            ("plant doStep, 100 us, carrier PWM, 400 rpm (median)", median, "us"),
            ("plant doStep 10th / 90th percentile", p10, f"us / {p90:.3f} us"),
            ("mean number of phases conducting in that run", conducting, "phases"),
        ]
        instructions = callgrind_per_step(driver, library, resources, work)
        if instructions is not None:
            rows.append(("plant doStep, instructions per step (callgrind, deterministic)", instructions, "instr"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


def callgrind_per_step(driver: Path, library: Path, resources: str, work: Path, steps: int = 3000) -> float | None:
    """Instructions inside fmi2DoStep per plant step; None when valgrind is not installed."""
    if shutil.which("valgrind") is None:
        return None
    total, _ = instructions_in_do_step([str(driver), str(library), resources, str(steps)], work)
    return total / (steps + 2000)  # the driver also runs 2000 warm-up steps


def optional_rows(module: str) -> list[BenchRow]:
    """Benchmarks of other parts, each a module with run() -> rows, when it is present."""
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError:
        return []
    return list(mod.run())


def main() -> int:
    rows = plant_step_cost()
    modules = (
        "benchmarks.controller",
        "benchmarks.master",
        "benchmarks.kernel",
        "benchmarks.compare",
        "benchmarks.sweep",
        "benchmarks.startup",
        "benchmarks.members",
        "benchmarks.fmi3",
    )
    for module in modules:
        rows += optional_rows(module)
    width = max(len(r[0]) for r in rows)
    print(f"{'benchmark'.ljust(width)}  value")
    for name, value, unit in rows:
        print(f"{name.ljust(width)}  {value:10.3f} {unit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
