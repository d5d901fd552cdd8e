"""The stepping kernel's benchmarks for `make bench`, measured in one run and side by side on the
default scenario (DPTC, 400 rpm, 5 N.m, free mechanics, carrier PWM, Jacobi, 1 s simulated):

- a plain C loop making the master's FMI calls on the same two FMUs (benchmarks/c/drive_loop.c,
  with the plan this module writes from a Master: the same start values, the same row layout),
- the master stepped by the native kernel, and by its Python loop,
- a master written on fmpy's own API (FMU2Slave.setReal / doStep / getReal / getInteger, lists
  in and out), the same calls per step,
- the set-up per FMU (instantiate + initialize; fmi2Reset + initialize on a Session's instance),
- the default scenario end to end (run_drive, set-up included) and the paper's table (12 runs).

Every figure is the median of REPEATS runs; the machine's load average is printed with them, and
the ratios (kernel / C loop) are of figures taken in the same run, so a loaded machine slows
both sides alike.

    python -m benchmarks.kernel     these rows only (about a minute)"""

from __future__ import annotations

import os
import statistics
import subprocess
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

from benchmarks.build import compile_driver
from benchmarks.timing import BenchRow, median_of, timed
from srm_cosim.cosim.master import Master, Session
from srm_cosim.drive.run import run_drive, scenario_settings
from srm_cosim.drive.scenario import Scenario, default_map
from srm_cosim.fmi.fmu import Fmu, coerce, unpacked
from srm_cosim.locations import fmu_path
from srm_cosim.paper.table import run_all

REPEATS = 5
STOP = 1.0  # s simulated: the default scenario's second


def default_master(scenario: Scenario, kernel: str | None = None, coupling: str | None = None) -> Master:
    """The Master run_drive builds for a scenario on the default map."""
    cmap = default_map()
    inputs, params = scenario_settings(cmap, scenario, coupling)
    return Master(
        cmap,
        coupling=coupling,
        step_size=scenario.step_size,
        inputs=inputs,
        overrides=params,
        progress=False,
        kernel=kernel,
    )


def plan(master: Master, stop_time: float, start_time: float = 0.0) -> str:
    """The plan of benchmarks/c/drive_loop.c for a master's run: its FMUs' libraries and start
    values, its row layout. Only for what the plain loop does: no unit conversion, no scenario
    input that changes during the run (the master sets the constant ones as start values)."""
    s = master.structure
    n = round((stop_time - start_time) / master.step_size)
    changing = [i.fmu for i in master.inputs if np.ptp(np.atleast_1d(i.values)[:n]) != 0.0]
    if changing or any(m.conversion for m in s.members):
        raise ValueError("drive_loop plans have no unit conversions and no changing scenario inputs")
    lines = [
        f"system {master.coupling} {start_time.hex()} {master.step_size.hex()} {n} {float(stop_time).hex()} "
        f"{s.width} {s.int_width} {len(s.members)}"
    ]
    for m in s.members:
        spec = master.cmap.fmus[m.name]
        md = master.descriptions[m.name]
        folder = Path(unpacked(spec.path))
        library = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        lines.append(f"fmu {library} {(folder / 'resources').as_uri()} {md.guid} {m.name}")
        variables = {v.name: v for v in md.modelVariables}
        for name, given in master.start_values(m.name).items():
            var = variables[name]
            value = coerce(var, given, m.name)
            if var.type == "Real":
                lines.append(f"set r{var.valueReference}={float(value).hex()}")
            elif var.type in ("Integer", "Enumeration"):
                lines.append(f"set i{var.valueReference}={int(value)}")
            elif var.type == "Boolean":
                lines.append(f"set b{var.valueReference}={int(bool(value))}")
            else:
                lines.append(f"set s{var.valueReference}={value}")
        lines.append(f"out {m.column} {len(m.output_vrs)} {' '.join(map(str, m.output_vrs))}")
        lines.append(f"int {m.int_column} {len(m.int_vrs)} {' '.join(map(str, m.int_vrs))}")
        for f in m.feeds:
            lines.append(f"feed {f.source} {f.column} {len(f.input_vrs)} {' '.join(map(str, f.input_vrs))}")
    return "\n".join(lines) + "\n"


def compile_loop(out: Path) -> Path:
    return compile_driver("drive_loop", out)


def run_loop(driver: Path, plan_text: str, work: Path, rows: bool = False) -> subprocess.CompletedProcess:
    path = work / "plan.txt"
    path.write_text(plan_text)
    return subprocess.run(
        [str(driver), str(path), *(["rows"] if rows else [])], capture_output=True, text=True, check=True
    )


def c_loop(driver: Path, plan_text: str, work: Path) -> tuple[float, list[float]]:
    """(the loop's wall time, the set-up time of each FMU) of one drive_loop run."""
    lines = [line.split() for line in run_loop(driver, plan_text, work).stdout.splitlines()]
    return next(float(v) for k, v in lines if k == "loop"), [float(v) for k, v in lines if k == "setup"]


def stepping(kernel: str, scenario: Scenario) -> float:
    master = default_master(scenario, kernel)
    master.run(scenario.stop_time)
    return master.timing["stepping"]


def fmpy_api_loop(scenario: Scenario, steps: int) -> float:
    """The wall time of `steps` Jacobi steps of the drive through fmpy's own API (lists in and
    out, its status checks): the same calls per step as the master's, the cost of a master
    written on fmpy."""
    master = default_master(scenario, "python")
    s = master.structure
    fmus = master._instantiate(0.0, scenario.stop_time)
    try:
        row = [0.0] * s.width
        calls = [(f.fmpy, list(m.output_vrs), m.column, list(m.int_vrs), m.feeds) for f, m in zip(fmus, s.members)]
        h = master.step_size
        clock = time.perf_counter()
        for k in range(steps):
            t = k * h
            for slave, _, _, _, feeds in calls:
                for feed in feeds:
                    slave.setReal(list(feed.input_vrs), row[feed.column : feed.column + len(feed.input_vrs)])
            for slave, *_ in calls:
                slave.doStep(t, h)
            for slave, vrs, column, int_vrs, _ in calls:
                row[column : column + len(vrs)] = slave.getReal(vrs)
                if int_vrs:
                    slave.getInteger(int_vrs)
        return time.perf_counter() - clock
    finally:
        for f in fmus:
            f.close()


def fmpy_call_costs(calls: int = 20000) -> dict[str, float]:
    """fmpy's own cost per call [s] of getReal, setReal (one variable) and doStep, on the Probe
    test FMU (whose step computes next to nothing)."""
    from srm_cosim.locations import test_fmu_path

    with Fmu(test_fmu_path("Probe"), "probe") as probe:
        probe.initialize()
        slave, vr = probe.fmpy, probe.refs(["u"])
        out = probe.refs(["clock"])
        costs = {}
        for name, call in (
            ("getReal", lambda k: slave.getReal(out)),
            ("setReal", lambda k: slave.setReal(vr, [1.0])),
            ("doStep", lambda k: slave.doStep(k * 1e-4, 1e-4)),
        ):
            clock = time.perf_counter()
            for k in range(calls):
                call(k)
            costs[name] = (time.perf_counter() - clock) / calls
        return costs


def setup_costs(repeats: int = 15) -> dict[str, tuple[float, float]]:
    """Per model: median (fresh instantiate + initialize, fmi2Reset + initialize) [s]."""
    costs = {}
    for model in ("SRMPlant", "DPTCController"):
        path = fmu_path(model)
        Fmu(path, "warm").close()  # the unpacking and the model description, once per process
        fresh, reset = [], []
        for _ in range(repeats):
            clock = time.perf_counter()
            fmu = Fmu(path, model)
            fmu.initialize({}, 0.0, 1.0)
            fresh.append(time.perf_counter() - clock)
            clock = time.perf_counter()
            fmu.reset()
            fmu.initialize({}, 0.0, 1.0)
            reset.append(time.perf_counter() - clock)
            fmu.close()
        costs[model] = (statistics.median(fresh), statistics.median(reset))
    return costs


def stepping_costs(scenario: Scenario, steps: int) -> tuple[float, float, float, tuple[float, float]]:
    """Per step: the plain C loop, the master on the native kernel and on the Python loop
    (interleaved, so the three see the same load); and the C loop's set-up of plant / controller."""
    plan_text = plan(default_master(scenario), STOP)
    c_runs, native_runs, python_runs = [], [], []
    with tempfile.TemporaryDirectory(prefix="srm_kernel_bench_") as folder:
        work = Path(folder)
        driver = compile_loop(work / "drive_loop")
        for _ in range(REPEATS):
            c_runs.append(c_loop(driver, plan_text, work)[0])
            native_runs.append(stepping("native", scenario))
            python_runs.append(stepping("python", scenario))
        c_setup = c_loop(driver, plan_text, work)[1]
    c_step, native_step, python_step = (statistics.median(r) / steps for r in (c_runs, native_runs, python_runs))
    return c_step, native_step, python_step, (c_setup[0], c_setup[1])


def end_to_end_costs(scenario: Scenario) -> dict[str, float]:
    """Whole runs, set-up included: the default scenario on each kernel and on a Session, the table."""
    costs = {}
    for kernel in ("native", "python"):
        costs[kernel] = median_of(timed(partial(run_drive, scenario, progress=False, kernel=kernel)), REPEATS)
    with Session() as session:
        run_drive(scenario, progress=False, session=session)
        costs["reused"] = median_of(timed(lambda: run_drive(scenario, progress=False, session=session)), REPEATS)
    costs["table"] = median_of(timed(lambda: run_all(progress=False)), 3)
    costs["table_python"] = median_of(timed(lambda: run_all(progress=False, kernel="python")), 3)
    return costs


def run() -> list[BenchRow]:
    load_before = os.getloadavg()[0]
    scenario = Scenario(stop_time=STOP)
    c_step, native_step, python_step, c_setup = stepping_costs(scenario, round(STOP / scenario.step_size))
    fmpy_step = statistics.median(fmpy_api_loop(scenario, 2000) for _ in range(3)) / 2000
    calls = fmpy_call_costs()
    setup = setup_costs()
    whole = end_to_end_costs(scenario)
    load_after = os.getloadavg()[0]
    h = scenario.step_size
    rows: list[BenchRow] = [
        ("kernel bench: load average (1 min, 2 cores) before / after", load_before, f"/ {load_after:.2f}"),
        ("drive step, plain C loop (drive_loop.c, median of 5 x 10,000 steps)", c_step * 1e6, "us"),
        ("drive step, master + native kernel (same run)", native_step * 1e6, "us"),
        ("drive step, master + Python loop (same run)", python_step * 1e6, "us"),
        ("drive step, a master on fmpy's API (setReal/doStep/getReal lists)", fmpy_step * 1e6, "us"),
        ("  native kernel / plain C loop (goal <= 1.2)", native_step / c_step, "x"),
        ("  Python loop / plain C loop", python_step / c_step, "x"),
        (
            "  faster than real time: C loop / native / Python (stepping only)",
            h / c_step,
            f"x / {h / native_step:.1f} x / {h / python_step:.1f} x",
        ),
        (
            "fmpy per call on Probe: getReal / setReal / doStep",
            calls["getReal"] * 1e6,
            f"us / {calls['setReal'] * 1e6:.2f} us / {calls['doStep'] * 1e6:.2f} us",
        ),
    ]
    for model, (fresh, reset) in setup.items():
        rows.append((f"set-up {model}: instantiate + initialize (goal <= 5 ms)", fresh * 1e3, "ms"))
        rows.append((f"  {model}: fmi2Reset + initialize (a Session's instance)", reset * 1e3, "ms"))
    return rows + [
        (
            "set-up in the plain C loop: plant / controller (instantiate..exit init)",
            c_setup[0] * 1e3,
            f"ms / {c_setup[1] * 1e3:.2f} ms",
        ),
        ("default scenario 1 s end to end (run_drive, set-up incl.), native", whole["native"], "s"),
        ("  = faster than real time by (goal >= 30)", STOP / whole["native"], "x"),
        ("  the same, Python loop", whole["python"], f"s = {STOP / whole['python']:.1f} x real time"),
        (
            "  the same on a Session's reused instances, native",
            whole["reused"],
            f"s = {STOP / whole['reused']:.1f} x real time",
        ),
        ("paper table, 12 runs in-process (run_all), native (goal < 2 s)", whole["table"], "s"),
        ("  the same, Python loop", whole["table_python"], "s"),
    ]


if __name__ == "__main__":
    for name, value, unit in run():
        print(f"{name:<75}  {value:10.3f} {unit}")
