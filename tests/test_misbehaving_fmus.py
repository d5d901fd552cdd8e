"""The master under misbehaving FMUs (docs/master.md, "Misbehaving FMUs"): the Fault test FMU
(tests/fmus/fault) hangs, outputs NaN, returns fmi2Discard, floods its logger or grows its memory
at a given step. Each case ends (or goes on) with a one-line message naming the FMU, the call or
variable and the time, and keeps the rows recorded before it: bit for bit a clean run's, and only
complete ones. Timeouts are short (1 s), so the file runs in seconds."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from srm_cosim import locations
from srm_cosim.cosim.connections import map_from_dict
from srm_cosim.cosim.isolate import run_isolated
from srm_cosim.cosim.limits import Limits
from srm_cosim.cosim.master import Master, SimulationError
from srm_cosim.fmi.fmu import FmuCallError

H = 1e-3
FAULT_STEP = 30  # the step from t = 0.030 s to 0.031 s misbehaves
KINDS = {"error": 1, "hang": 4, "nan": 5, "discard": 6, "flood": 7, "grow": 8}
AT_INITIALIZATION = -2
KERNELS = pytest.mark.parametrize("kernel", ["native", "python"])


@pytest.fixture(scope="module")
def fault_fmu():
    path = locations.test_fmu_path("Fault")
    if not path.is_file():
        pytest.fail(f"{path} is missing: run `make test` (it builds the test FMUs)")
    return path


def fault_map(fault_fmu, probe_fmu, kind=None, step=FAULT_STEP, amount=1000, loop=True, **coupling) -> dict:
    """'source' (a Probe) reports the time to 'faulty', which misbehaves at `step`; with `loop`
    faulty's y feeds back into the source."""
    parameters = {"fault_step": step if kind else -1, "fault_kind": KINDS.get(kind, 0), "fault_amount": amount}
    connections = {"source.clock": "faulty.u", **({"faulty.y": "source.u"} if loop else {})}
    source = {"path": str(probe_fmu), **({} if loop else {"inputs": {"u": 0.0}})}
    return {
        "fmus": {"source": source, "faulty": {"path": str(fault_fmu), "parameters": parameters}},
        "connections": connections,
        "coupling": {"step_size": H, **coupling},
    }


def master(fault_fmu, probe_fmu, kind=None, kernel=None, limits=None, **options):
    cmap = map_from_dict(fault_map(fault_fmu, probe_fmu, kind, **options))
    return Master(cmap, step_size=H, progress=False, kernel=kernel, limits=limits)


def failure(run_master, stop=0.1, isolated=False):
    with pytest.raises(SimulationError) as err:
        run_isolated(run_master, stop) if isolated else run_master.run(stop)
    return str(err.value), err.value.result


@pytest.fixture(scope="module")
def clean(fault_fmu, probe_fmu):
    return master(fault_fmu, probe_fmu, kernel="python").run(0.1)


def assert_kept(result, clean, points: int):
    """The first `points` points, equal to the clean run's bit for bit."""
    assert len(result.time) == points
    np.testing.assert_array_equal(result.time, clean.time[:points])
    for fmu, signals in clean.signals.items():
        for name, values in signals.items():
            np.testing.assert_array_equal(result.signals[fmu][name], values[:points], err_msg=f"{fmu}.{name}")


def cli(map_file, out, *extra, stop="0.1"):
    return subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "run", "--connections", str(map_file), "--stop-time", stop]
        + ["--step", str(H), "--output", str(out), "--quiet", *extra],
        capture_output=True,
        text=True,
        timeout=120,
    )


def csv_rows(path) -> list[str]:
    return path.read_text().splitlines()[1:]


# ---------------------------------------------------------------------- a hang
HUNG = "faulty: the process running the FMUs was killed: the call did not return within 1 s (call_timeout)"


@pytest.mark.parametrize("isolated", [False, True], ids=["timeout-alone", "isolated"])
def test_a_hanging_step_is_killed_after_the_call_timeout(fault_fmu, probe_fmu, clean, isolated):
    """Without --isolate a call timeout moves the run into the child by itself."""
    text, result = failure(master(fault_fmu, probe_fmu, "hang", limits=Limits(call_timeout=1.0)), isolated=isolated)
    assert f"{HUNG} in fmi2DoStep in the step from t = 0.03 s" in text
    assert_kept(result, clean, FAULT_STEP + 1)


def test_a_hang_in_the_initialization_names_the_call(fault_fmu, probe_fmu):
    run_master = master(fault_fmu, probe_fmu, "hang", step=AT_INITIALIZATION, limits=Limits(call_timeout=1.0))
    text, result = failure(run_master)
    assert f"{HUNG} in fmi2ExitInitializationMode before the first step" in text
    assert len(result.time) == 0


def test_the_cli_call_timeout_writes_what_was_recorded(fault_fmu, probe_fmu, tmp_path):
    map_file = tmp_path / "hang.json"
    map_file.write_text(json.dumps(fault_map(fault_fmu, probe_fmu, "hang")))
    proc = cli(map_file, tmp_path / "out", "--call-timeout", "1")
    assert proc.returncode == 1, proc.stderr
    assert f"{HUNG} in fmi2DoStep in the step from t = 0.03 s" in proc.stderr
    rows = csv_rows(tmp_path / "out" / "faulty.csv")
    assert len(rows) == FAULT_STEP + 1 and rows[-1].split(",")[0] == "0.03"


def test_the_map_sets_the_call_timeout(fault_fmu, probe_fmu):
    cmap = map_from_dict(fault_map(fault_fmu, probe_fmu, "hang", call_timeout=1.0))
    assert cmap.limits.call_timeout == 1.0
    text, _ = failure(Master(cmap, step_size=H, progress=False))
    assert HUNG in text


# ---------------------------------------------------------------------- NaN and Inf
@KERNELS
def test_a_nan_output_stops_the_run_at_the_fmu_that_made_it(fault_fmu, probe_fmu, clean, kernel):
    """faulty.y is NaN at t = 0.031 s; the Probe it feeds refuses it a step later (an fmi2Error):
    the message names the NaN's maker first."""
    text, result = failure(master(fault_fmu, probe_fmu, "nan", kernel))
    assert text.startswith("co-simulation stopped: faulty: output y is nan at t = 0.031 s (nonfinite = stop")
    assert_kept(result, clean, FAULT_STEP + 1)


@KERNELS
def test_a_nan_output_warns_once_per_variable(fault_fmu, probe_fmu, kernel):
    run_master = master(fault_fmu, probe_fmu, "nan", kernel, limits=Limits(nonfinite="warn"), loop=False)
    result = run_master.run(0.1)
    warned = [note for note in result.notes if "nonfinite = warn" in note]
    assert warned == ["faulty: output y is nan at t = 0.031 s (nonfinite = warn: noted once)"]
    assert len(result.time) == 101 and np.isnan(result["faulty.y"][FAULT_STEP + 1 :]).all()


def test_a_nan_at_the_start_time_keeps_no_row(fault_fmu, probe_fmu):
    """Item 5 of issue 24: a row appears only when every FMU's values for it are in and finite."""
    text, result = failure(master(fault_fmu, probe_fmu, "nan", step=AT_INITIALIZATION))
    assert "faulty: output y is nan at t = 0 s" in text
    assert len(result.time) == 0 and all(len(v) == 0 for s in result.signals.values() for v in s.values())


def test_the_cli_stops_at_a_nan_and_writes_the_rows_before(fault_fmu, probe_fmu, tmp_path):
    map_file = tmp_path / "nan.json"
    map_file.write_text(json.dumps(fault_map(fault_fmu, probe_fmu, "nan")))
    proc = cli(map_file, tmp_path / "out")
    assert proc.returncode == 1, proc.stderr
    assert "srm-cosim: co-simulation stopped: faulty: output y is nan at t = 0.031 s" in proc.stderr
    assert len(csv_rows(tmp_path / "out" / "faulty.csv")) == FAULT_STEP + 1


# ---------------------------------------------------------------------- fmi2Discard
DISCARDED = "faulty: fmi2DoStep returned fmi2Discard at t = 0.03 s: the FMU could not complete the step"


@pytest.mark.parametrize(("kernel", "isolated"), [("native", False), ("python", False), (None, True)])
def test_a_discarded_step_stops_the_run_at_its_start(fault_fmu, probe_fmu, clean, kernel, isolated):
    text, result = failure(master(fault_fmu, probe_fmu, "discard", kernel), isolated=isolated)
    assert f"{DISCARDED} (its last successful time: 0.03 s); the run stops at the step's start" in text
    assert_kept(result, clean, FAULT_STEP + 1)


def test_the_cli_reports_a_discard(fault_fmu, probe_fmu, tmp_path):
    map_file = tmp_path / "discard.json"
    map_file.write_text(json.dumps(fault_map(fault_fmu, probe_fmu, "discard")))
    proc = cli(map_file, tmp_path / "out")
    assert proc.returncode == 1, proc.stderr
    assert DISCARDED in proc.stderr
    assert len(csv_rows(tmp_path / "out" / "faulty.csv")) == FAULT_STEP + 1


# ---------------------------------------------------------------------- a log flood
@KERNELS
def test_a_log_flood_is_cut_and_counted(fault_fmu, probe_fmu, clean, kernel):
    """1000 lines a step from step 30: 70,000 lines in 0.1 s, of which the first 10,000 are kept."""
    result = master(fault_fmu, probe_fmu, "flood", kernel).run(0.1)
    notes = [note for note in result.notes if "log lines" in note]
    assert len(notes) == 1 and notes[0].startswith("faulty: 60,000 log lines (")
    assert "dropped after the first 10,000 (limit: 10,000 lines" in notes[0]
    assert_kept(result, clean, 101)


def test_the_cli_prints_the_dropped_count_once(fault_fmu, probe_fmu, tmp_path):
    """500 lines a step from the first: 50,000 lines, 1,000 kept; the count printed in one line."""
    data = fault_map(fault_fmu, probe_fmu, "flood", step=0, amount=500)
    map_file = tmp_path / "flood.json"
    map_file.write_text(json.dumps(data))
    proc = cli(map_file, tmp_path / "out", "--log-limit", "1000")
    assert proc.stderr.count("log lines") <= 1, proc.stderr
    lines = [line for line in (proc.stdout + proc.stderr).splitlines() if "log lines" in line]
    assert len(lines) == 1 and "faulty: 49,000 log lines (" in lines[0], proc.stdout + proc.stderr
    assert "dropped after the first 1,000 (limit: 1,000 lines" in lines[0]


# ---------------------------------------------------------------------- memory growth
@pytest.mark.parametrize("isolated", [False, True], ids=["limit-alone", "isolated"])
def test_memory_growth_ends_at_the_memory_limit(fault_fmu, probe_fmu, clean, isolated):
    """50 MB a step from step 0 under a 400 MB limit: a malloc fails after some 8 steps (the child's
    address space at its start, against which the limit is set, may shrink a little), in the child;
    without the limit all 100 steps would take 5 GB."""
    run_master = master(fault_fmu, probe_fmu, "grow", step=0, amount=50, limits=Limits(memory_limit=400))
    text, result = failure(run_master, isolated=isolated)
    assert "faulty: fmi2DoStep returned fmi2Error at t = " in text and "malloc of 50 MB failed (out of memory)" in text
    assert "of its memory limit of 400 MB (memory_limit)" in text
    assert 1 <= len(result.time) <= 12
    assert_kept(result, clean, len(result.time))


def test_the_cli_memory_limit(fault_fmu, probe_fmu, tmp_path):
    map_file = tmp_path / "grow.json"
    map_file.write_text(json.dumps(fault_map(fault_fmu, probe_fmu, "grow", step=0, amount=50)))
    proc = cli(map_file, tmp_path / "out", "--memory-limit", "400")
    assert proc.returncode == 1, proc.stderr
    assert "malloc of 50 MB failed (out of memory)" in proc.stderr
    assert 1 <= len(csv_rows(tmp_path / "out" / "faulty.csv")) <= 12


# ---------------------------------------------------------------------- failures at the start
def test_a_failing_first_step_keeps_the_complete_start_row(fault_fmu, probe_fmu, clean):
    text, result = failure(master(fault_fmu, probe_fmu, "error", step=0, kernel="native"))
    assert "faulty: fmi2DoStep returned fmi2Error at t = 0 s" in text
    assert_kept(result, clean, 1)


def test_a_failing_initialization_records_nothing(fault_fmu, probe_fmu, tmp_path):
    with pytest.raises(FmuCallError) as err:
        master(fault_fmu, probe_fmu, "error", step=AT_INITIALIZATION).run(0.1)
    assert "faulty: fmi2ExitInitializationMode returned fmi2Error" in str(err.value)
    map_file = tmp_path / "init.json"
    map_file.write_text(json.dumps(fault_map(fault_fmu, probe_fmu, "error", step=AT_INITIALIZATION)))
    proc = cli(map_file, tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    assert "fails on purpose (fmi2Error) (fmi2ExitInitializationMode returned fmi2Error at t = 0 s)" in proc.stderr
    assert not (tmp_path / "out" / "faulty.csv").exists()


def test_a_failing_initialization_in_isolation_is_the_same_error(fault_fmu, probe_fmu):
    """The child's FmuCallError reaches the parent whole (it pickles by its parts)."""
    with pytest.raises(FmuCallError) as err:
        run_isolated(master(fault_fmu, probe_fmu, "error", step=AT_INITIALIZATION), 0.1)
    assert err.value.function == "fmi2ExitInitializationMode" and err.value.instance == "faulty"
    assert "fails on purpose" in str(err.value)


def test_pending_is_refused_with_a_message(fault_fmu):
    """fmi2Pending comes only from an asynchronous step, which the master never asks for."""
    from srm_cosim.fmi.fmu import Fmu

    with Fmu(fault_fmu, "faulty") as fmu:
        with pytest.raises(FmuCallError) as err:
            fmu.check("fmi2DoStep", 5, 0.02)
    assert str(err.value).startswith(
        "faulty: fmi2DoStep returned fmi2Pending at t = 0.02 s: only an asynchronous step may return it"
    )


def test_a_session_run_with_a_timeout_runs_in_the_child_on_fresh_instances(fault_fmu, probe_fmu, clean):
    from srm_cosim.cosim.master import Session

    with Session() as session:
        run_master = master(fault_fmu, probe_fmu, "hang", limits=Limits(call_timeout=1.0))
        with pytest.raises(SimulationError) as err:
            run_master.run(0.1, session=session)
        assert not session._instances  # nothing was instantiated in this process
    assert HUNG in str(err.value)
    assert any("on fresh instances, not on the session's" in note for note in err.value.result.notes)
