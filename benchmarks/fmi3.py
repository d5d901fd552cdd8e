"""`make bench` rows for the FMI 3.0 builds of our FMUs (issue 21) beside the FMI 2.0 ones: the
same C cores behind another FMI layer, so the difference is the layer and its importer's path.

- the master's stepping time per communication step of the default DPTC scenario
  (`Master.timing["stepping"]`, set-up excluded) with both FMUs of either build, each on the
  native kernel (it steps FMI 3.0 members of Float64 and Int32 scalars, as ours are) and on the
  Python loop;
- fmpy's simulate_fmu of the plant alone, wall time per step;
- the plant's doStep called from ctypes in a tight loop (fmi2DoStep / fmi3DoStep), per call.

    python -m benchmarks.fmi3    these rows only (about half a minute)"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from benchmarks.members import STOP, stepping_times
from benchmarks.timing import BenchRow, best_of, timed
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.locations import fmu3_path, fmu_path

REPEATS = 3
PLANT_START = {"speed_mode": 1, "omega_set": 41.9, "duty[1]": 0.3}
LOOP_STEPS = 20000


def master_per_step(plant: Path, controller: Path, kernel: str) -> float:
    """The median stepping time per step [us] of the default scenario on these FMUs."""
    scenario = Scenario(stop_time=STOP)
    with stepping_times() as times:
        for _ in range(REPEATS):
            run_drive(scenario, plant=plant, controller=controller, progress=False, kernel=kernel)
    return sorted(times)[len(times) // 2] / round(STOP / scenario.step_size) * 1e6


def fmpy_per_step(fmu: Path) -> float:
    """simulate_fmu of the plant alone over STOP, wall time per step [us] (best of 3)."""
    steps = round(STOP / 1e-4)
    run = timed(lambda: simulate_fmu(str(fmu), start_values=PLANT_START, stop_time=STOP, output_interval=1e-4))
    return best_of(run, 3) / steps * 1e6


def do_step_loop(fmu: Path, version: int) -> float:
    """The plant's doStep from ctypes, LOOP_STEPS times after initialization: us per call."""
    md = read_model_description(str(fmu))
    work = tempfile.mkdtemp(prefix="srm_bench_fmi3_")
    try:
        unzipdir = extract(str(fmu), work)
        kind = FMU2Slave if version == 2 else FMU3Slave
        slave = kind(
            guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b"
        )
        slave.instantiate()
        if version == 2:
            slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        handle, h = slave.component, 1e-4
        if version == 2:
            step = slave.dll.fmi2DoStep
            step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
            call = lambda t: step(handle, t, h, 1)  # noqa: E731
        else:
            step = slave.dll.fmi3DoStep
            flags = [ctypes.c_bool() for _ in range(3)]
            last = ctypes.c_double()
            pointers = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]
            step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + [ctypes.c_void_p] * 4
            call = lambda t: step(handle, t, h, True, *pointers)  # noqa: E731
        started = time.perf_counter()
        for k in range(LOOP_STEPS):
            if call(k * h) != 0:
                raise RuntimeError(f"doStep failed at step {k}")
        elapsed = time.perf_counter() - started
        slave.terminate()
        slave.freeInstance()
        return elapsed / LOOP_STEPS * 1e6
    finally:
        shutil.rmtree(work, ignore_errors=True)


def run() -> list[BenchRow]:
    plant2, controller2 = fmu_path("SRMPlant"), fmu_path("DPTCController")
    plant3, controller3 = fmu3_path("SRMPlant"), fmu3_path("DPTCController")
    if not (plant3.is_file() and controller3.is_file()):
        return [("fmi3: the FMI 3.0 builds are missing (make fmus builds dist/fmi3/)", 0.0, "")]
    return [
        (
            "fmi3: drive step, our FMUs FMI 2.0 builds, native kernel",
            master_per_step(plant2, controller2, "native"),
            "us",
        ),
        (
            "fmi3: drive step, our FMUs FMI 2.0 builds, Python loop",
            master_per_step(plant2, controller2, "python"),
            "us",
        ),
        (
            "fmi3: drive step, our FMUs FMI 3.0 builds, native kernel",
            master_per_step(plant3, controller3, "native"),
            "us",
        ),
        (
            "fmi3: drive step, our FMUs FMI 3.0 builds, Python loop",
            master_per_step(plant3, controller3, "python"),
            "us",
        ),
        ("fmi3: fmpy simulate_fmu, SRMPlant FMI 2.0 build, per step", fmpy_per_step(plant2), "us"),
        ("fmi3: fmpy simulate_fmu, SRMPlant FMI 3.0 build, per step", fmpy_per_step(plant3), "us"),
        ("fmi3: SRMPlant fmi2DoStep from ctypes, per call", do_step_loop(plant2, 2), "us"),
        ("fmi3: SRMPlant fmi3DoStep from ctypes, per call", do_step_loop(plant3, 3), "us"),
    ]


if __name__ == "__main__":
    for row_name, value, unit in run():
        print(f"{row_name:72s} {value:10.3f} {unit}")
