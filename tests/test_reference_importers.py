"""Every shipped reference case runs unchanged in the importers users check with: its stop time is a
whole number of steps in binary floating point (what fmusim checks before it runs a case), and
every single-FMU case, with its .opt's start values and its _in.csv, reproduces its _ref.csv in
fmpy.simulate_fmu, in libcosim (OSP) and, when it is installed, in the Rust fmusim (fmi-sim)."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.traces.compare import Options, compare_traces, read_options, read_trace
from srm_cosim.traces.store import REFERENCES, Case, find_cases, read_scenario

CASES = find_cases(REFERENCES)
SINGLE = [c for c in CASES if not c.is_drive]
HERE = Path(__file__).resolve().parent
# the Rust fmusim (crate fmi-sim) when on PATH; the C fmusim of the Reference FMUs has another
# command line
FMUSIM = shutil.which("fmi-sim")


def grid(case: Case) -> list[tuple[str, float, float, float]]:
    """(file, start, stop, step) of every run a case holds, as its files write them."""
    if case.is_drive:
        scenario = read_scenario(case.folder / "scenario.toml").scenario
        runs = [("scenario.toml", 0.0, scenario.stop_time, scenario.step_size)]
    else:
        runs = []
    for opt in sorted(case.folder.glob("*_ref.opt")):
        o = read_options(opt)
        runs.append((opt.name, o.start_time, o.stop_time, o.step_size))
    return runs


def fmu_of(case: Case, plant_fmu: Path, controller_fmu: Path) -> Path:
    return plant_fmu if case.model == "SRMPlant" else controller_fmu


def worst(result: dict[str, np.ndarray], reference: dict[str, np.ndarray]) -> str:
    """The largest |difference| over the signals, absolute and relative to the signal's range."""
    pairs = [
        (float(np.max(np.abs(result[n] - reference[n]))), float(np.ptp(reference[n])) or 1.0, n)
        for n in reference
        if n != "time"
    ]
    absolute, span, name = max(pairs)
    relative = max(p[0] / p[1] for p in pairs)
    return f"{absolute:.2g} abs ({name}), {relative:.2g} of a range at most"


def options_of(case: Case) -> Options:
    return read_options(case.folder / f"{case.model}_ref.opt")


# ---------------------------------------------------------------------------------- the time grid
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_every_shipped_case_is_a_whole_number_of_steps_in_floating_point(case):
    for name, start, stop, step in grid(case):
        quotient = (stop - start) / step  # the division every importer makes, in binary64
        # fmusim (rust-fmi, fmi-sim): refused unless fract(quotient) is within f64 epsilon of 0
        assert quotient - math.floor(quotient) <= sys.float_info.epsilon, f"{name}: {stop}/{step} = {quotient!r}"
        assert quotient == int(quotient), f"{name}: {quotient!r}"
        if not case.is_drive:  # and the reference holds every communication point t_0..t_N
            rows = len(read_trace(case.folder / f"{case.model}_ref.csv")["time"])
            assert rows == int(quotient) + 1, name


# ---------------------------------------------------------------------------------- fmpy
def fmpy_run(fmu: Path, case: Case) -> dict[str, np.ndarray]:
    """The case through plain fmpy.simulate_fmu: the _in.csv as its structured input array."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    options = options_of(case)
    result = simulate_fmu(
        str(fmu),
        start_time=options.start_time,
        stop_time=options.stop_time,
        output_interval=options.step_size,
        start_values=options.start_values,
        input=read_csv(case.folder / f"{case.model}_in.csv"),
    )
    return {name: np.asarray(result[name], dtype=float) for name in result.dtype.names}


@pytest.mark.parametrize("case", SINGLE, ids=lambda c: c.name)
def test_fmpy_simulate_fmu_reproduces_the_single_fmu_case(case, plant_fmu, controller_fmu):
    result = fmpy_run(fmu_of(case, plant_fmu, controller_fmu), case)
    reference = read_trace(case.folder / f"{case.model}_ref.csv")
    assert list(result) == list(reference)  # fmpy records every output, in model-description order
    report = compare_traces(result, reference, options_of(case), "strict", label=f"fmpy {case.name}")
    assert report.passed, [(s.name, s.first_violation, s.max_abs) for s in report.failed]
    print(f"\n{case.name}: fmpy.simulate_fmu within {worst(result, reference)}")


# ---------------------------------------------------------------------------------- libcosim
def libcosim_run(fmu: Path, case: Case, out: Path) -> dict[str, np.ndarray]:
    """The case in libcosim, in a child process (libcosim takes the process down with a failing
    FMU): every output after each step, t_1..t_N."""
    proc = subprocess.run(
        [sys.executable, str(HERE / "libcosim_case_run.py"), str(fmu), str(case.folder), case.model, str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert proc.returncode == 0, proc.stderr
    assert "error" not in proc.stderr.lower(), proc.stderr
    report = json.loads(out.read_text())
    options = options_of(case)
    assert report["current_time_ns"] == round(options.stop_time * 1e9)
    reference = read_trace(case.folder / f"{case.model}_ref.csv")
    return {"time": reference["time"][1:], **{k: np.array(v) for k, v in report["outputs"].items()}}


@pytest.mark.parametrize("case", SINGLE, ids=lambda c: c.name)
def test_libcosim_reproduces_the_single_fmu_case(case, plant_fmu, controller_fmu, tmp_path):
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (the test extra)")
    result = libcosim_run(fmu_of(case, plant_fmu, controller_fmu), case, tmp_path / "libcosim.json")
    reference = {k: v[1:] for k, v in read_trace(case.folder / f"{case.model}_ref.csv").items()}
    # libcosim hands the FMU t_k = k * 100000 ns / 1e9, which differs from k * 1e-4 in the last
    # bit; the plant places its PWM edges from t_k, so its outputs move in the last bits (5.5e-13
    # of a signal's range at most, v_mean), within strict; the controller samples and does not.
    report = compare_traces(result, reference, options_of(case), "strict", label=f"libcosim {case.name}")
    assert report.passed, [(s.name, s.first_violation, s.max_abs) for s in report.failed]
    print(f"\n{case.name}: libcosim within {worst(result, reference)}")


# ---------------------------------------------------------------------------------- fmusim (Rust)
def fmusim_run(fmu: Path, case: Case, out: Path) -> dict[str, np.ndarray]:
    """The case in fmi-sim 0.7 (crates.io): its command line as its options.rs declares it (the
    common options after the co-simulation subcommand; one --init-values per start value)."""
    options = options_of(case)
    args = [FMUSIM or "fmi-sim", "--model", str(fmu), "--input-file", str(case.folder / f"{case.model}_in.csv")]
    args += ["--output-file", str(out), "co-simulation", "--output-interval", repr(options.step_size)]
    args += ["-s", repr(options.start_time), "-f", repr(options.stop_time)]
    for name, value in options.start_values.items():
        args += ["--init-values", f"{name}={value}"]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with out.open(newline="") as f:
        rows = list(csv.reader(f))
    names = [n.strip().strip('"') for n in rows[0]]
    values = np.array([[float(x) for x in row] for row in rows[1:] if row])
    return {name: values[:, j] for j, name in enumerate(names)}


@pytest.mark.parametrize("case", SINGLE, ids=lambda c: c.name)
def test_fmusim_reproduces_the_single_fmu_case(case, plant_fmu, controller_fmu, tmp_path):
    if FMUSIM is None:
        pytest.skip("the Rust fmusim (fmi-sim) is not on PATH: `cargo install fmi-sim` (needs libclang)")
    result = fmusim_run(fmu_of(case, plant_fmu, controller_fmu), case, tmp_path / "fmusim.csv")
    reference = read_trace(case.folder / f"{case.model}_ref.csv")
    assert len(result["time"]) == len(reference["time"])
    report = compare_traces(result, reference, options_of(case), "strict", label=f"fmusim {case.name}")
    assert report.passed, [(s.name, s.first_violation, s.max_abs) for s in report.failed]
    print(f"\n{case.name}: fmusim within {worst(result, reference)}")
