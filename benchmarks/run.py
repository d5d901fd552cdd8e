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


def preset_items(fmu: Path, preset: str) -> list[str]:
    """The plant's values of a drive preset as the driver's settings, r<vr>=<value>."""
    from fmpy import read_model_description

    from srm_cosim.drive.presets import preset_named

    refs = {v.name: v.valueReference for v in read_model_description(str(fmu)).modelVariables}
    return [f"r{refs[name]}={value!r}" for name, value in preset_named(preset).parameters("plant").items()]


def plant_step_cost(steps: int = 50000) -> list[BenchRow]:
    fmu = ROOT / "dist" / "SRMPlant.fmu"
    gen_dir = ROOT / "build" / "release" / "SRMPlant" / "gen"
    work = Path(tempfile.mkdtemp(prefix="srm_bench_"))
    try:
        unzipdir = Path(extract(str(fmu), unzipdir=str(work / "fmu")))
        driver = compile_driver("plant_bench", work / "plant_bench", gen_dir)
        library = unzipdir / "binaries" / "linux64" / "SRMPlant.so"
        resources = (unzipdir / "resources").as_uri()
        rows: list[BenchRow] = []
        for preset, settings in (("ideal", []), ("bench", ["-", *preset_items(fmu, "bench")])):
            result = subprocess.run(
                [str(driver), str(library), resources, str(steps), *settings],
                capture_output=True,
                text=True,
                check=True,
            )
            median, p10, p90, conducting = map(float, result.stdout.split())
            label = "" if preset == "ideal" else ", bench preset (losses, dead time, soft link, sensor)"
            rows += [
                (f"plant doStep, 100 us, carrier PWM, 400 rpm{label} (median)", median, "us"),
                (f"plant doStep{label} 10th / 90th percentile", p10, f"us / {p90:.3f} us"),
                (f"mean number of phases conducting in that run{label}", conducting, "phases"),
            ]
            instructions = callgrind_per_step(driver, library, resources, work, settings)
            if instructions is not None:
                rows.append((f"plant doStep{label}, instructions per step (callgrind)", instructions, "instr"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


def callgrind_per_step(
    driver: Path, library: Path, resources: str, work: Path, settings: list[str], steps: int = 3000
) -> float | None:
    """Instructions inside fmi2DoStep per plant step; None when valgrind is not installed."""
    if shutil.which("valgrind") is None:
        return None
    total, _ = instructions_in_do_step([str(driver), str(library), resources, str(steps), *settings], work)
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
