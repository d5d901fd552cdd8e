"""`make bench` rows for FMUs of every version and kind in the drive (issue 20): the master's
stepping time per communication step of the default DPTC scenario with the plant swapped, from
`Master.timing["stepping"]` (set-up excluded), for

- our SRMPlant (FMI 2.0 CS, C) on the native kernel and on the Python loop: the reference;
- the plant of tests/foreign/srm_plant.py exported by pythonfmu (FMI 2.0 CS, Python) and by
  pythonfmu3 (FMI 3.0 CS, arrays): the same model, so the difference is the FMI 3.0 path;
- AveragedPlantME (FMI 2.0 ME, C) under CVODE and forward Euler, and the pythonfmu3 plant as
  FMI 3.0 ME under CVODE: the cost of integrating in the master.

The pythonfmu rows need the test extra (pythonfmu, pythonfmu3); without it they are left out and
a row says so.

    python -m benchmarks.members    these rows only (about half a minute)"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from benchmarks.timing import BenchRow
from srm_cosim.cosim.connections import load_map
from srm_cosim.cosim.master import Master
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.locations import test_fmu_path

ROOT = Path(__file__).resolve().parents[1]
FOREIGN = ROOT / "tests" / "foreign"
STOP = 0.05  # s: 500 steps
REPEATS = 3


@contextmanager
def stepping_times() -> Iterator[list[float]]:
    """The stepping time [s] of every Master.run while inside."""
    times: list[float] = []
    original = Master.run

    def keep(master: Master, *args: object, **kwargs: object) -> object:
        result = original(master, *args, **kwargs)  # type: ignore[arg-type]
        times.append(master.timing["stepping"])
        return result

    Master.run = keep  # type: ignore[assignment,method-assign]
    try:
        yield times
    finally:
        Master.run = original  # type: ignore[method-assign]


def _map(folder: Path, plant: Path, solver: str | None) -> Path:
    text = (ROOT / "docs" / "examples" / "default_map.toml").read_text()
    text = text.replace("../../dist/", str(ROOT / "dist") + "/").replace(
        str(ROOT / "dist" / "SRMPlant.fmu"), str(plant)
    )
    if plant.name != "SRMPlant.fmu":
        entry = "parameters = { speed_mode = 0 }" + (f"\nsolver = {solver}" if solver else "")
        text = text.replace("parameters = { pwm_mode = 1, speed_mode = 0 }", entry)
    path = folder / f"{plant.stem}-{abs(hash(solver))}.toml"
    path.write_text(text)
    return path


def per_step(cmap_path: Path, kernel: str | None = None) -> float:
    """The median stepping time per step [us] of the default scenario on this map."""
    scenario = Scenario(stop_time=STOP)
    with stepping_times() as times:
        for _ in range(REPEATS):
            run_drive(scenario, cmap=load_map(cmap_path), progress=False, kernel=kernel)
    return sorted(times)[len(times) // 2] / round(STOP / scenario.step_size) * 1e6


def _built(tool: str, folder: Path, *scripts: str) -> Path | None:
    exporter = shutil.which(tool) or str(Path(sys.executable).with_name(tool))
    try:
        done = subprocess.run(
            [exporter, "build", "-f", *(str(FOREIGN / s) for s in scripts), "-d", str(folder)], capture_output=True
        )
    except OSError:
        return None
    found = sorted(folder.glob("*.fmu"))
    return found[0] if done.returncode == 0 and found else None


def run() -> list[BenchRow]:
    with tempfile.TemporaryDirectory(prefix="srm_bench_members_") as name:
        work = Path(name)
        ours = _map(work, ROOT / "dist" / "SRMPlant.fmu", None)
        rows: list[BenchRow] = [
            ("kinds: drive step, SRMPlant FMI 2.0 CS (C), native kernel", per_step(ours, "native"), "us"),
            ("kinds: drive step, SRMPlant FMI 2.0 CS (C), Python loop", per_step(ours, "python"), "us"),
        ]
        me2 = test_fmu_path("AveragedPlantME")
        if me2.is_file():
            for solver, label in (('"cvode"', "CVODE rtol 1e-6"), ('{ name = "euler", step = 1e-5 }', "Euler 10 us")):
                rows.append(
                    (
                        f"kinds: drive step, AveragedPlantME FMI 2.0 ME (C), {label}",
                        per_step(_map(work, me2, solver)),
                        "us",
                    )
                )
        (work / "p2").mkdir()
        (work / "p3").mkdir()
        fmi2 = _built("pythonfmu", work / "p2", "srm_plant.py")
        fmi3 = _built("pythonfmu3", work / "p3", "srm_plant3.py", "srm_plant.py")
        if fmi2 is None or fmi3 is None:
            return [*rows, ("kinds: pythonfmu / pythonfmu3 plants left out (the test extra is not installed)", 0.0, "")]
        rows += [
            ("kinds: drive step, pythonfmu plant FMI 2.0 CS (Python)", per_step(_map(work, fmi2, None)), "us"),
            ("kinds: drive step, pythonfmu3 plant FMI 3.0 CS (Python, arrays)", per_step(_map(work, fmi3, None)), "us"),
            (
                "kinds: drive step, pythonfmu3 plant FMI 3.0 ME, CVODE rtol 1e-6",
                per_step(_map(work, fmi3, '"cvode"')),
                "us",
            ),
        ]
    return rows


if __name__ == "__main__":
    for row_name, value, unit in run():
        print(f"{row_name:72s} {value:10.3f} {unit}")
