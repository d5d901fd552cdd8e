"""`make bench` rows for DPTCController: the cost of one control period per method.

Inputs: one realistic trajectory, recorded once from a closed loop (SRMPlant at 400 rpm held
speed, DPTC, T_ref = 5 N.m, 4 electrical periods = 750 control periods, about a third of them in
commutation). Every method then replays the same sampled inputs, so all do the same work.

- Wall time: the FMU's library is called directly through ctypes with preallocated value
  reference and value buffers (no fmpy wrapper, no allocation per call); only fmi2DoStep is
  timed, one period at a time, and the median is reported. The cost of timing an empty FMI call
  the same way (fmi2GetStatus) is reported too: it is the floor the ctypes path adds.
- Instructions (if valgrind is on the PATH): a small C driver (benchmarks/c/controller_bench.c,
  compiled at bench time with the FMUs' strict warnings)
  replays the trajectory through dlopen'ed fmi2 functions under callgrind with
  --toggle-collect=fmi2DoStep, so only instructions inside doStep count: total / periods, for all
  periods and for the commutation periods alone (the expensive ones, where DPTC evaluates its
  n_alloc + 1 candidates). A C driver rather than Python keeps valgrind's run short and the
  count free of interpreter noise; the counted code is the same either way.
"""

from __future__ import annotations

import ctypes
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from fmpy import extract, read_model_description

from benchmarks.build import compile_driver
from benchmarks.timing import BenchRow, instructions_in_do_step
from srm_cosim.fmi.fmu import Fmu
from srm_cosim.locations import fmu_path
from srm_cosim.machine.geometry import Geometry
from srm_cosim.machine.speed import rpm_to_rad_per_s

TS = 1e-4
SPEED_RPM = 400.0
INPUTS = ("i[1]", "i[2]", "i[3]", "theta", "omega", "T_ref_in")
CONFIGS = [
    ("DPTC n_alloc=10", {"method": 4, "n_alloc": 10}),
    ("DPTC n_alloc=40", {"method": 4, "n_alloc": 40}),
    ("FCS-MPTC", {"method": 2}),
    ("DITC", {"method": 1}),
    ("PWM-DITC", {"method": 3}),
]


def record_trajectory(plant_fmu: Path, controller_fmu: Path, periods: int = 4) -> list[tuple[Any, ...]]:
    """Sampled controller inputs (i1..i3, theta, omega, T_ref_in) and whether DPTC commutated."""
    geometry = Geometry.of_fmu(plant_fmu)
    if geometry is None:
        raise ValueError(f"{plant_fmu} ships no machine data")
    omega = rpm_to_rad_per_s(SPEED_RPM)
    n_settle, n = 600, int(round(periods * geometry.electrical_period / omega / TS))
    sampled = ("i[1]", "i[2]", "i[3]", "theta", "omega")
    duties = [f"duty[{k}]" for k in (1, 2, 3)]
    rows = []
    with Fmu(plant_fmu, "plant") as plant, Fmu(controller_fmu, "controller") as ctrl:
        plant.initialize({"speed_mode": 1, "pwm_mode": 1, "omega_set": omega})
        ctrl.initialize({"method": 4, "control_mode": 1, "T_ref_in": 5.0})
        for k in range(n_settle + n):
            y, d = plant.get_reals(sampled), ctrl.get_reals(duties)
            ctrl.set_reals(sampled, y)
            plant.set_reals(duties, d)
            ctrl.do_step(TS, k * TS)
            plant.do_step(TS, k * TS)
            if k >= n_settle:
                rows.append((*y, 5.0, ctrl.get_integers(["alloc_index"])[0] >= 0))
    return rows


def time_method(
    controller_fmu: Path, params: dict[str, int], trajectory: list[tuple[Any, ...]]
) -> tuple[float, float, float]:
    """Median fmi2DoStep wall time [us] over the trajectory and over its commutation periods, and
    the median of an empty FMI call timed the same way."""
    with Fmu(controller_fmu, "timed") as s:
        s.initialize({"control_mode": 1, **params})
        comp, n_in = s.component, len(INPUTS)
        vr = (ctypes.c_uint * n_in)(*s.refs(INPUTS))
        val = (ctypes.c_double * n_in)()
        do_step, set_real, get_status = s.c_do_step, s.c_set_real, s.fmpy.dll.fmi2GetStatus
        status = ctypes.c_int()
        cost, empty, comm = [], [], []
        clock = time.perf_counter_ns
        for rep in range(4):
            for k, row in enumerate(trajectory):
                val[:] = list(row[:n_in])
                s.check("fmi2SetReal", set_real(comp, vr, n_in, val))
                t = (rep * len(trajectory) + k) * TS
                a = clock()
                rc = do_step(comp, t, TS, 1)
                b = clock()
                get_status(comp, 0, ctypes.byref(status))
                c = clock()
                s.check("fmi2DoStep", rc, t)
                cost.append(b - a)
                empty.append(c - b)
                if row[6]:
                    comm.append(b - a)
    return statistics.median(cost) / 1e3, statistics.median(comm) / 1e3, statistics.median(empty) / 1e3


def count_instructions(controller_fmu: Path, work: Path, trajectory: list[tuple], params: dict) -> float:
    """Instructions per fmi2DoStep under callgrind (toggle-collect on fmi2DoStep), replayed by the
    C driver benchmarks/c/controller_bench.c."""
    unzipdir = work / "cg_fmu"
    if not unzipdir.exists():
        extract(str(controller_fmu), unzipdir=str(unzipdir))
    md = read_model_description(str(unzipdir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    driver = work / "driver"
    if not driver.exists():
        compile_driver("controller_bench", driver)
    inputs = work / "inputs.txt"
    header = " ".join(str(vr[n]) for n in INPUTS) + f" {vr['method']} {vr['n_alloc']} {vr['control_mode']}\n"
    inputs.write_text(header + "".join(" ".join(f"{x:.17g}" for x in row[:6]) + "\n" for row in trajectory))
    library = unzipdir / "binaries" / "linux64" / "DPTCController.so"
    command = [
        str(driver),
        str(library),
        (unzipdir / "resources").as_uri(),
        md.guid,
        str(inputs),
        str(params["method"]),
        str(params.get("n_alloc", 10)),
    ]
    total, printed = instructions_in_do_step(command, work)
    return total / int(printed.split()[-1])  # the driver prints the number of periods it ran


def run() -> list[BenchRow]:
    plant_fmu, controller_fmu = fmu_path("SRMPlant"), fmu_path("DPTCController")
    work = Path(tempfile.mkdtemp(prefix="srm_bench_controller_"))
    rows: list[BenchRow] = []
    try:
        trajectory = record_trajectory(plant_fmu, controller_fmu)
        commutation = [r for r in trajectory if r[6]]
        floor = float("inf")
        for label, params in CONFIGS:
            median, median_comm, empty = time_method(controller_fmu, params, trajectory)
            floor = min(floor, empty)
            rows.append(
                (
                    f"controller doStep, {label}, 400 rpm: median all / commutation (ctypes)",
                    median,
                    f"us / {median_comm:.3f} us",
                )
            )
        rows.append(("controller: an empty FMI call timed the same way (median)", floor, "us"))
        if shutil.which("valgrind"):
            for label, params in CONFIGS:
                every = count_instructions(controller_fmu, work, trajectory, params)
                comm = count_instructions(controller_fmu, work, commutation, params)
                rows.append(
                    (
                        f"controller doStep, {label}: instructions per period (all / commutation)",
                        every,
                        f"instr / {comm:.0f} instr",
                    )
                )
        rows.append(("controller trajectory: periods in DPTC commutation", len(commutation), f"of {len(trajectory)}"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


if __name__ == "__main__":
    for name, value, unit in run():
        print(f"{name:<80} {value:12.3f} {unit}")
