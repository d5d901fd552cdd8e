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

ROOT = Path(__file__).resolve().parents[1]
Row = tuple[str, float, str]


def compile_driver(source: Path, gen_dir: Path | None, out: Path) -> Path:
    """Compiles a bench driver of fmu_src/bench/ into the executable `out`.

    The compiler and the strict warnings are build_fmu.py's (one definition for the FMUs and
    the drivers that time them), with the FMI headers and the driver's own folder on the path.

    Parameters:
        source: the driver's C file
        gen_dir: a model's generated folder, for a driver that takes value references from its
            model_vars.h (which needs fmu_src/common too); None for a driver that does not
        out: the executable to write
    Returns:
        out
    """
    build_scripts = str(ROOT / "build_scripts")
    if build_scripts not in sys.path:
        sys.path.insert(0, build_scripts)
    import build_fmu

    include = [source.parent, *([gen_dir, ROOT / "fmu_src" / "common"] if gen_dir else []), build_fmu.fmi_headers()]
    cmd = [
        *build_fmu.c_compiler(),
        *build_fmu.WARNINGS,
        "-O2",
        *(f"-I{d}" for d in include),
        str(source),
        "-o",
        str(out),
        "-ldl",
        "-lm",
    ]
    subprocess.run(cmd, check=True)
    return out


def plant_step_cost(steps: int = 50000) -> list[Row]:
    fmu = ROOT / "dist" / "SRMPlant.fmu"
    gen_dir = ROOT / "build" / "release" / "SRMPlant" / "gen"
    work = Path(tempfile.mkdtemp(prefix="srm_bench_"))
    try:
        unzipdir = Path(extract(str(fmu), unzipdir=str(work / "fmu")))
        driver = compile_driver(ROOT / "fmu_src" / "bench" / "plant_bench.c", gen_dir, work / "plant_bench")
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


def instructions_in_do_step(command: list[str], work: Path) -> tuple[int, str]:
    """Runs a bench driver under valgrind's callgrind, counting only the instructions inside
    fmi2DoStep (repeatable where wall time on a shared machine is not): the count and what the
    driver printed."""
    out = work / "callgrind.out"
    cmd = ["valgrind", "--tool=callgrind", "--toggle-collect=fmi2DoStep", f"--callgrind-out-file={out}", *command]
    result = subprocess.run(cmd, capture_output=True, text=True, check=True)
    totals = [line for line in out.read_text().splitlines() if line.startswith(("summary:", "totals:"))]
    return int(totals[-1].split()[1]), result.stdout


def callgrind_per_step(driver: Path, library: Path, resources: str, work: Path, steps: int = 3000) -> float | None:
    """Instructions inside fmi2DoStep per plant step; None when valgrind is not installed."""
    if shutil.which("valgrind") is None:
        return None
    total, _ = instructions_in_do_step([str(driver), str(library), resources, str(steps)], work)
    return total / (steps + 2000)  # the driver also runs 2000 warm-up steps


def optional_rows(module: str) -> list[Row]:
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
