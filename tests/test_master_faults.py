"""The master under faults: an FMU (tests/fmus/fault, the Fault test FMU) that at a given step
returns fmi2Error, returns fmi2Fatal, or crashes its process with a segmentation fault. No recorded
data is lost: what was recorded up to the failing step is handed back (and the CLI writes it), bit
for bit what a run without the fault recorded, and the message names the FMU and the time.

In-process, a crash takes the process with it (nothing in the process survives a segmentation
fault in an FMU's code); `run_isolated` / `srm-cosim run --isolate` run the FMU calls in a child
process whose recording lives in shared memory (python_harness/srm_cosim/isolate.py). The tests
take the master through Master.run and run_isolated only, so they hold for whichever stepping
kernel the master uses."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from srm_cosim import locations
from srm_cosim.cosim.connections import map_from_dict
from srm_cosim.cosim.isolate import run_isolated
from srm_cosim.cosim.master import Master, SimulationError

H = 1e-3
FAULT_STEP = 30  # the step from t = 0.030 s to 0.031 s fails
KINDS = {"error": 1, "fatal": 2, "segfault": 3}


@pytest.fixture(scope="module")
def fault_fmu():
    path = locations.test_fmu_path("Fault")
    if not path.is_file():
        pytest.fail(f"{path} is missing: run `make test` (it builds the test FMUs)")
    return path


def fault_map(fault_fmu, probe_fmu, kind: str | None) -> dict:
    """'source' (a Probe) reports the time; 'faulty' holds it and fails at FAULT_STEP."""
    parameters = {"fault_step": FAULT_STEP if kind else -1, "fault_kind": KINDS.get(kind, 0)}
    return {
        "fmus": {"source": {"path": str(probe_fmu)}, "faulty": {"path": str(fault_fmu), "parameters": parameters}},
        "connections": {"source.clock": "faulty.u", "faulty.y": "source.u"},
        "coupling": {"step_size": H},
    }


def run(fault_fmu, probe_fmu, kind, isolated: bool, kernel: str | None = None):
    master = Master(map_from_dict(fault_map(fault_fmu, probe_fmu, kind)), step_size=H, progress=False, kernel=kernel)
    return run_isolated(master, 0.1) if isolated else master.run(0.1)


@pytest.fixture(scope="module")
def clean(fault_fmu, probe_fmu):
    return run(fault_fmu, probe_fmu, None, False)


def assert_kept_until_the_fault(result, clean):
    """The points t_0 .. t_30 (the fault is in the step after t_30), equal to the clean run's."""
    assert len(result.time) == FAULT_STEP + 1
    np.testing.assert_array_equal(result.time, clean.time[: FAULT_STEP + 1])
    for fmu, signals in clean.signals.items():
        assert set(result.signals[fmu]) == set(signals)
        for name, values in signals.items():
            np.testing.assert_array_equal(result.signals[fmu][name], values[: FAULT_STEP + 1], err_msg=f"{fmu}.{name}")


@pytest.mark.parametrize(
    ("isolated", "kernel"),
    [(False, "native"), (False, "python"), (True, None)],
    ids=["in-process-native", "in-process-python", "isolated"],
)
@pytest.mark.parametrize("kind", ["error", "fatal"])
def test_an_error_or_fatal_status_keeps_every_recorded_point(fault_fmu, probe_fmu, clean, kind, isolated, kernel):
    with pytest.raises(SimulationError) as err:
        run(fault_fmu, probe_fmu, kind, isolated, kernel)
    label = {"error": "fmi2Error", "fatal": "fmi2Fatal"}[kind]
    assert f"faulty: fmi2DoStep returned {label} at t = 0.03 s" in str(err.value)
    assert "fails on purpose" in str(err.value)
    assert_kept_until_the_fault(err.value.result, clean)


def test_a_crash_in_isolation_keeps_every_recorded_point_and_names_the_fmu(fault_fmu, probe_fmu, clean, capfd):
    with pytest.raises(SimulationError) as err:
        run(fault_fmu, probe_fmu, "segfault", True)
    # the message is the parent's; the child leaves no traceback dump in the test log
    assert "Fatal Python error" not in capfd.readouterr().err
    text = str(err.value)
    assert (
        "faulty: the process running the FMUs died of signal 11 (SIGSEGV) in fmi2DoStep in the step from t = 0.03 s"
        in text
    )
    assert_kept_until_the_fault(err.value.result, clean)


def test_isolation_gives_the_in_process_result_of_a_clean_run(fault_fmu, probe_fmu, clean):
    """Bit for bit what an in-process run gives (on whichever kernel it ran); the isolated child
    steps in the Python loop, whose calls it notes, and says so."""
    isolated = run(fault_fmu, probe_fmu, None, True)
    assert isolated.kernel == "python"
    assert any(note.startswith("isolated: the steps ran in the Python loop") for note in isolated.notes)
    np.testing.assert_array_equal(isolated.time, clean.time)
    for fmu, signals in clean.signals.items():
        for name, values in signals.items():
            np.testing.assert_array_equal(isolated.signals[fmu][name], values)


def test_a_fatal_fmu_is_not_called_again(fault_fmu, probe_fmu):
    """After fmi2Fatal FMI 2.0 allows no call at all, fmi2FreeInstance included: the wrapper marks
    the instance and its close() calls nothing."""
    from srm_cosim.fmi.fmu import Fmu, FmuCallError

    fmu = Fmu(fault_fmu, "faulty")
    fmu.initialize({"fault_step": 0, "fault_kind": 2})
    with pytest.raises(FmuCallError):
        fmu.do_step(H)
    assert fmu.fatal
    fmu.close()
    assert fmu.freed


def cli(map_file, out, *extra):
    return subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "run", "--connections", str(map_file), "--stop-time", "0.1"]
        + ["--step", str(H), "--output", str(out), "--quiet", *extra],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_cli_with_isolate_writes_what_was_recorded_before_a_crash(fault_fmu, probe_fmu, clean, tmp_path):
    map_file = tmp_path / "crash.json"
    map_file.write_text(json.dumps(fault_map(fault_fmu, probe_fmu, "segfault")))
    proc = cli(map_file, tmp_path / "out", "--isolate")
    assert proc.returncode == 1, proc.stderr
    assert (
        "faulty: the process running the FMUs died of signal 11 (SIGSEGV) in fmi2DoStep in the step from t = 0.03 s"
        in proc.stderr
    )
    lines = (tmp_path / "out" / "faulty.csv").read_text().splitlines()
    assert len(lines) == 1 + FAULT_STEP + 1
    assert lines[-1].split(",")[0] == "0.03"


def test_without_isolate_a_crash_takes_the_process(fault_fmu, probe_fmu, tmp_path):
    """What --isolate is for: in-process, the segmentation fault ends the CLI by its signal."""
    map_file = tmp_path / "crash.json"
    map_file.write_text(json.dumps(fault_map(fault_fmu, probe_fmu, "segfault")))
    proc = cli(map_file, tmp_path / "out")
    assert proc.returncode == -11
