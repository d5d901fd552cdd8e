"""One FMU of the whole drive (fmu_manipulation_toolbox container): it passes fmpy's validator,
exposes the drive's inputs, outputs and parameters under clear names, and runs in fmpy and in
libcosim exactly as `srm-cosim run` couples plant and controller."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from srm_cosim.drive.operating_point import table_scenario
from srm_cosim.drive.run import run_drive
from srm_cosim.interop.drive_fmu import INPUTS, build_drive_fmu
from srm_cosim.machine.speed import rpm_to_rad_per_s

STOP = 0.0282  # 1.5 electrical periods at 400 rpm
# what the container says when it is instantiated, at error level, whatever the importer
CONTAINER_LOG = "Solver configure"


@pytest.fixture(scope="module")
def drive_fmu(tmp_path_factory, plant_fmu, controller_fmu) -> Path:
    return build_drive_fmu(tmp_path_factory.mktemp("drive") / "SRMDrive.fmu", plant_fmu, controller_fmu)


def our_run(method: int, rpm: float) -> dict[str, np.ndarray]:
    run = run_drive(table_scenario(method, rpm, STOP), progress=False)
    return {"time": run.result.time, **run.result.signals["plant"], **run.result.signals["controller"]}


def operating_point(method: int, rpm: float) -> dict[str, float]:
    """The drive FMU's settings for a table point: omega in rad/s, the PI's preload the load
    plus friction (B = 0.005 N.m.s/rad). The speed goes through the scenario's conversion, so
    both runs start from the same bits (400 * 2 pi / 60 computed here differs in the last one)."""
    omega = rpm_to_rad_per_s(rpm)
    assert omega == pytest.approx(rpm * 2 * math.pi / 60, rel=1e-15)
    return {
        "controller.method": method,
        "omega_ref": omega,
        "T_load": 5.0,
        "plant.omega_0": omega,
        "controller.T_ref_0": 5.0 + 0.005 * omega,
    }


def test_the_drive_fmu_validates_and_exposes_the_drive(drive_fmu):
    assert validate_fmu(str(drive_fmu)) == []
    md = read_model_description(str(drive_fmu))
    assert md.coSimulation.modelIdentifier == "SRMDrive"
    assert float(md.defaultExperiment.stepSize) == 1e-4
    by_causality: dict[str, set[str]] = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, set()).add(v.name)
    assert by_causality["input"] == {"omega_ref", "T_load", "T_ref_in"}
    for name in ("i[1]", "i[2]", "i[3]", "T_e", "T_e_mean", "omega", "theta", "duty[1]", "duty[3]", "T_ref"):
        assert name in by_causality["output"]
    for name in ("controller.method", "plant.pwm_mode", "plant.omega_0", "controller.T_ref_0", "plant.U_dc"):
        assert name in by_causality["parameter"]


@pytest.mark.parametrize("method, rpm", [(4, 400.0), (1, 800.0)])
def test_fmpy_runs_the_drive_fmu_as_our_master_does(drive_fmu, method, rpm):
    rows = simulate_fmu(
        str(drive_fmu),
        stop_time=STOP,
        step_size=1e-4,
        output_interval=1e-4,
        start_values=operating_point(method, rpm),
    )
    ours = our_run(method, rpm)
    assert len(rows) == len(ours["time"])
    assert np.allclose(rows["time"], ours["time"], rtol=0, atol=1e-15)
    compared = [n for n in rows.dtype.names[1:] if n in ours]
    assert set(compared) == set(ours) - {"time"}  # every output of both FMUs
    # the container steps both FMUs from the same outputs (parallel: Jacobi) at its own t0 + k*h,
    # as our master does: the same calls with the same arguments, so the same bits
    for name in compared:
        assert np.array_equal(rows[name].astype(float), ours[name]), name


@pytest.mark.slow
def test_libcosim_runs_the_drive_fmu_as_our_master_does(drive_fmu, tmp_path):
    out = tmp_path / "libcosim.json"
    settings = [f"{k}={v!r}" for k, v in operating_point(4, 400.0).items()]
    script = Path(__file__).resolve().parent / "libcosim_ssp_run.py"
    proc = subprocess.run(
        [sys.executable, str(script), "fmu", str(drive_fmu), str(STOP), "1e-4", str(out), *settings],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert proc.returncode == 0, proc.stderr
    # what libcosim logs as errors: its FMI Library on two of the container's variables, and
    # the container's own instantiation message; nothing else
    errors = [line for line in proc.stderr.splitlines() if "[error]" in line]
    assert all("Start attribute is required" in line or CONTAINER_LOG in line for line in errors), errors
    report = json.loads(out.read_text())
    assert report["ok"] and report["current_time_ns"] == round(STOP * 1e9)
    signals = report["slaves"]["drive"]
    ours = our_run(4, 400.0)
    assert signals["time_ns"] == [k * 100_000 for k in range(1, len(ours["time"]))]
    for name, values in signals.items():
        if name != "time_ns":
            assert np.array_equal(np.array(values, dtype=float), ours[name][1:]), name


def test_the_drive_fmu_carries_the_units_of_the_fmus_it_wraps(drive_fmu, plant_fmu, controller_fmu):
    """Issue 22, item 10: the container declared no UnitDefinitions and no unit (omega_ref: rad/s
    or rpm?). Every Real variable now has its embedded variable's unit and display unit, and the
    unit definitions are the embedded FMUs' (fmpy validates the references)."""
    md = read_model_description(str(drive_fmu))
    embedded = {
        "plant": read_model_description(str(plant_fmu)),
        "controller": read_model_description(str(controller_fmu)),
    }
    own = {role: {v.name: v for v in m.modelVariables} for role, m in embedded.items()}
    assert {u.name for u in md.unitDefinitions} == {u.name for m in embedded.values() for u in m.unitDefinitions}
    checked = 0
    for var in md.modelVariables:
        if var.type != "Real" or var.causality == "independent":
            continue
        role, _, rest = var.name.partition(".")
        if rest and role in own:
            source = own[role][rest]
        elif var.causality == "input":
            source = own[INPUTS[var.name][0][0]][INPUTS[var.name][0][1]]
        else:
            source = next(
                own[r][var.name] for r in own if var.name in own[r] and own[r][var.name].causality == "output"
            )
        assert (var.unit, var.displayUnit) == (source.unit, source.displayUnit), var.name
        checked += 1
    assert checked > 60
    by_name = {v.name: v for v in md.modelVariables}
    assert (by_name["omega_ref"].unit, by_name["omega_ref"].displayUnit) == ("rad/s", "rpm")
