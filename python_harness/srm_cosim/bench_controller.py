"""`make bench` rows for DPTCController: the cost of one control period per method.

Inputs: one realistic trajectory, recorded once from a closed loop (SRMPlant at 400 rpm held
speed, DPTC, T_ref = 5 N.m, 4 electrical periods = 750 control periods, about a third of them in
commutation). Every method then replays the same sampled inputs, so all do the same work.

- Wall time: the FMU's library is called directly through ctypes with preallocated value
  reference and value buffers (no fmpy wrapper, no allocation per call); only fmi2DoStep is
  timed, one period at a time, and the median is reported. The cost of timing an empty FMI call
  the same way (fmi2GetStatus) is reported too: it is the floor the ctypes path adds.
- Instructions (if valgrind is on the PATH): a small C driver (fmu_src/bench/controller_bench.c,
  compiled at bench time with the FMUs' strict warnings)
  replays the trajectory through dlopen'ed fmi2 functions under callgrind with
  --toggle-collect=fmi2DoStep, so only instructions inside doStep count: total / periods, for all
  periods and for the commutation periods alone (the expensive ones, where DPTC evaluates its
  n_alloc + 1 candidates). A C driver rather than Python keeps valgrind's run short and the
  count free of interpreter noise; the counted code is the same either way.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parents[2]
Row = tuple[str, float, str]
TS = 1e-4
RPM = 9.549296585513721
INPUTS = ("i[1]", "i[2]", "i[3]", "theta", "omega", "T_ref_in")
CONFIGS = [("DPTC n_alloc=10", {"method": 4, "n_alloc": 10}), ("DPTC n_alloc=40", {"method": 4, "n_alloc": 40}),
           ("FCS-MPTC", {"method": 2}), ("DITC", {"method": 1}), ("PWM-DITC", {"method": 3})]


def record_trajectory(plant_fmu: Path, controller_fmu: Path, work: Path, periods: int = 4) -> list[tuple]:
    """Sampled controller inputs (i1..i3, theta, omega, T_ref_in) and whether DPTC commutated."""
    omega = 400.0 / RPM
    n_settle, n = 600, int(round(periods * math.radians(45.0) / omega / TS))
    plant = _slave(plant_fmu, work / "plant", {"speed_mode": 1, "pwm_mode": 1, "omega_set": omega})
    ctrl = _slave(controller_fmu, work / "ctrl", {"method": 4, "control_mode": 1, "T_ref_in": 5.0})
    p_vr = [plant.vr[n] for n in ("i[1]", "i[2]", "i[3]", "theta", "omega")]
    c_in = [ctrl.vr[n] for n in ("i[1]", "i[2]", "i[3]", "theta", "omega")]
    duty_c, duty_p = [ctrl.vr[f"duty[{k}]"] for k in (1, 2, 3)], [plant.vr[f"duty[{k}]"] for k in (1, 2, 3)]
    rows = []
    for k in range(n_settle + n):
        y, d = plant.getReal(p_vr), ctrl.getReal(duty_c)
        ctrl.setReal(c_in, y)
        plant.setReal(duty_p, d)
        ctrl.doStep(k * TS, TS)
        plant.doStep(k * TS, TS)
        if k >= n_settle:
            rows.append((*y, 5.0, ctrl.getInteger([ctrl.vr["alloc_index"]])[0] >= 0))
    for s in (plant, ctrl):
        s.terminate()
        s.freeInstance()
    return rows


def _slave(fmu: Path, unzipdir: Path, values: dict) -> FMU2Slave:
    extract(str(fmu), unzipdir=str(unzipdir))
    md = read_model_description(str(unzipdir))
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=fmu.stem)
    s.vr = {v.name: v.valueReference for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for name, value in values.items():
        if types[name] == "Integer":
            s.setInteger([s.vr[name]], [int(value)])
        else:
            s.setReal([s.vr[name]], [float(value)])
    s.exitInitializationMode()
    return s


def time_method(controller_fmu: Path, work: Path, params: dict, trajectory: list[tuple]) -> tuple[float, float, float]:
    """Median fmi2DoStep wall time [us] over the trajectory and over its commutation periods, and
    the median of an empty FMI call timed the same way."""
    s = _slave(controller_fmu, work / "timed", {"control_mode": 1, **params})
    lib, comp = s.dll, s.component
    n_in = len(INPUTS)
    vr = (ctypes.c_uint * n_in)(*[s.vr[n] for n in INPUTS])
    val = (ctypes.c_double * n_in)()
    do_step, set_real, get_status = lib.fmi2DoStep, lib.fmi2SetReal, lib.fmi2GetStatus
    status = ctypes.c_int()
    cost, empty, comm = [], [], []
    clock = time.perf_counter_ns
    for rep in range(4):
        for k, row in enumerate(trajectory):
            val[:] = row[:n_in]
            if set_real(comp, vr, n_in, val) != 0:
                raise RuntimeError("fmi2SetReal failed")
            t = (rep * len(trajectory) + k) * TS
            a = clock()
            rc = do_step(comp, ctypes.c_double(t), ctypes.c_double(TS), 1)
            b = clock()
            get_status(comp, 0, ctypes.byref(status))
            c = clock()
            if rc != 0:
                raise RuntimeError("fmi2DoStep failed")
            cost.append(b - a)
            empty.append(c - b)
            if row[6]:
                comm.append(b - a)
    s.terminate()
    s.freeInstance()
    return statistics.median(cost) / 1e3, statistics.median(comm) / 1e3, statistics.median(empty) / 1e3


def count_instructions(controller_fmu: Path, work: Path, trajectory: list[tuple], params: dict) -> float:
    """Instructions per fmi2DoStep under callgrind (toggle-collect on fmi2DoStep), replayed by the
    C driver fmu_src/bench/controller_bench.c."""
    from srm_cosim.bench import compile_driver
    unzipdir = work / "cg_fmu"
    if not unzipdir.exists():
        extract(str(controller_fmu), unzipdir=str(unzipdir))
    md = read_model_description(str(unzipdir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    driver = work / "driver"
    if not driver.exists():
        compile_driver(ROOT / "fmu_src" / "bench" / "controller_bench.c", None, driver)
    inputs = work / "inputs.txt"
    header = " ".join(str(vr[n]) for n in INPUTS) + f" {vr['method']} {vr['n_alloc']} {vr['control_mode']}\n"
    inputs.write_text(header + "".join(" ".join(f"{x:.17g}" for x in row[:6]) + "\n" for row in trajectory))
    out = work / "callgrind.out"
    library = unzipdir / "binaries" / "linux64" / "DPTCController.so"
    cmd = ["valgrind", "--tool=callgrind", "--toggle-collect=fmi2DoStep", f"--callgrind-out-file={out}",
           str(driver), str(library), (unzipdir / "resources").as_uri(), md.guid, str(inputs),
           str(params["method"]), str(params.get("n_alloc", 10))]
    result = subprocess.run(cmd, capture_output=True, text=True, check=True)
    periods = int(result.stdout.split()[-1])
    totals = [line for line in out.read_text().splitlines() if line.startswith(("summary:", "totals:"))]
    return int(totals[-1].split()[1]) / periods


def run() -> list[Row]:
    plant_fmu, controller_fmu = ROOT / "dist" / "SRMPlant.fmu", ROOT / "dist" / "DPTCController.fmu"
    work = Path(tempfile.mkdtemp(prefix="srm_bench_controller_"))
    rows: list[Row] = []
    try:
        trajectory = record_trajectory(plant_fmu, controller_fmu, work)
        commutation = [r for r in trajectory if r[6]]
        floor = None
        for label, params in CONFIGS:
            median, median_comm, empty = time_method(controller_fmu, work, params, trajectory)
            floor = empty if floor is None else min(floor, empty)
            rows.append((f"controller doStep, {label}, 400 rpm: median all / commutation (ctypes)", median,
                         f"us / {median_comm:.3f} us"))
        rows.append(("controller: an empty FMI call timed the same way (median)", floor, "us"))
        if shutil.which("valgrind"):
            for label, params in CONFIGS:
                every = count_instructions(controller_fmu, work, trajectory, params)
                comm = count_instructions(controller_fmu, work, commutation, params)
                rows.append((f"controller doStep, {label}: instructions per period (all / commutation)", every,
                             f"instr / {comm:.0f} instr"))
        rows.append(("controller trajectory: periods in DPTC commutation", len(commutation),
                     f"of {len(trajectory)}"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


if __name__ == "__main__":
    for name, value, unit in run():
        print(f"{name:<80} {value:12.3f} {unit}")
