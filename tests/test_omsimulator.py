"""OpenModelica's OMSimulator runs the SSP export-ssp writes, unchanged: through its Python API it
reads our step and a weakly coupled (co-simulation) root system from its annotation, and runs as
`srm-cosim run --ssp` does within the closed-loop tubes; and `OMSimulator drive.ssp` runs as users
would type it. Skipped, with the reason, where OMSimulator is not installed (PyPI's omsimulator
is an sdist that downloads OMSimulator's binaries from build.openmodelica.org when it is built:
docs/interop.md)."""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.drive.scenario import default_map
from srm_cosim.interop.ssp import export_drive_ssp
from srm_cosim.interop.ssp_write import accumulated_stop
from srm_cosim.traces.cases import DRIVE_CONTROLLER_TOLERANCES, DRIVE_PLANT_TOLERANCES
from srm_cosim.traces.compare import Options, compare_traces, read_trace
from srm_cosim.traces.store import REFERENCES

HERE = Path(__file__).resolve().parent
STEP = 1e-4
# 1.5 electrical periods at 400 rpm, as tests/test_ssp.py; on OMSimulator's clock, which adds the
# step to its time (a stop the sum falls short of would add a sliver step the controller refuses)
STOP = accumulated_stop(0.0, 0.0282, STEP)
TOLERANCES = {"plant": DRIVE_PLANT_TOLERANCES, "controller": DRIVE_CONTROLLER_TOLERANCES}
OMS_PYTHON = importlib.util.find_spec("OMSimulator") is not None
OMS_COMMAND = shutil.which("OMSimulator")


@pytest.fixture(scope="module")
def drive_ssp(tmp_path_factory, plant_fmu, controller_fmu) -> Path:
    path, _ = export_drive_ssp(tmp_path_factory.mktemp("oms") / "drive.ssp", default_map(plant_fmu, controller_fmu))
    return path


def oms_traces(result: Path) -> dict[str, dict[str, np.ndarray]]:
    """OMSimulator's CSV result (names model.system.component.variable) per component, one row
    per time (the last row written at a time, should it write one twice)."""
    with result.open(newline="") as f:
        rows = [row for row in csv.reader(f) if row]
    names = [n.strip().strip('"') for n in rows[0]]
    by_time = {float(row[0]): [float(x) for x in row] for row in rows[1:]}
    values = np.array([by_time[t] for t in sorted(by_time)])
    traces: dict[str, dict[str, np.ndarray]] = {"plant": {}, "controller": {}}
    for j, name in enumerate(names[1:], start=1):
        parts = name.split(".")
        if len(parts) >= 2 and parts[-2] in traces:
            traces[parts[-2]][parts[-1]] = values[:, j]
    for trace in traces.values():
        trace["time"] = values[:, 0]
    return traces


def our_traces(ssp: Path, out: Path) -> dict[str, dict[str, np.ndarray]]:
    cmd = ["run", "--ssp", str(ssp), "--stop-time", repr(STOP), "--quiet", "--no-plot", "--output", str(out)]
    proc = subprocess.run([sys.executable, "-m", "srm_cosim.cli", *cmd], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return {fmu: read_trace(out / f"{fmu}.csv") for fmu in ("plant", "controller")}


@pytest.mark.skipif(not OMS_PYTHON, reason="OMSimulator is not importable (pip install omsimulator: docs/interop.md)")
def test_omsimulator_python_api_runs_the_exported_ssp_as_our_master_does(drive_ssp, tmp_path):
    result, out = tmp_path / "oms.csv", tmp_path / "oms.json"
    proc = subprocess.run(
        [sys.executable, str(HERE / "omsimulator_run.py"), str(drive_ssp), repr(STOP), str(result), str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    report = json.loads(out.read_text()) if out.is_file() else {}
    assert proc.returncode == 0, (report, proc.stdout[-2000:], proc.stderr[-2000:])
    assert report["step"] == STEP  # from our oms:FixedStepMaster, not its default 1e-3
    assert report["time"] == STOP
    theirs, ours = oms_traces(result), our_traces(drive_ssp, tmp_path / "ours")
    # OMSimulator's clock adds h to its time, so the plant, which integrates exactly the step it
    # is handed, gets steps that differ from h in the last bits (as from fmpy's clock), and the
    # closed loop feeds them back: the closed-loop tubes of the drive references (1000 times the
    # largest last-bit spread measured, 1e5 below what R +1 % does) on the signals they keep
    for fmu, tolerances in TOLERANCES.items():
        assert len(theirs[fmu]["time"]) == len(ours[fmu]["time"])
        assert np.allclose(theirs[fmu]["time"], ours[fmu]["time"], rtol=1e-12, atol=0)
        theirs[fmu]["time"] = ours[fmu]["time"]
        signals = [n for n in read_trace(REFERENCES / "drive" / "dptc_400rpm" / f"{fmu}_ref.csv") if n != "time"]
        options = Options(tube=[(p, 0.0, dy) for p, _, _, _, dy in tolerances])
        report_ = compare_traces(theirs[fmu], ours[fmu], options, "tube", signals, f"OMSimulator {fmu}")
        assert report_.passed, [(s.name, s.first_violation, s.max_abs) for s in report_.failed]
        worst = max((float(np.max(np.abs(theirs[fmu][n] - ours[fmu][n]))), n) for n in signals)
        print(f"\nOMSimulator {fmu}: largest difference {worst[0]:.2g} ({worst[1]})")


@pytest.mark.skipif(OMS_COMMAND is None, reason="the OMSimulator command is not on PATH")
def test_omsimulator_command_runs_the_exported_ssp_as_users_would(drive_ssp, tmp_path):
    proc = subprocess.run([str(OMS_COMMAND), str(drive_ssp)], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "error" not in (proc.stdout + proc.stderr).lower(), proc.stdout[-2000:] + proc.stderr[-2000:]
