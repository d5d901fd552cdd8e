"""The co-simulation master against known answers: the delay each coupling mode gives, a time
grid without drift, FMU swapping through a user map, map validation, and failures."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.cosim.connections import MapError, load_map, map_from_dict
from srm_cosim.cosim.master import InputSignal, Master, SimulationError
from srm_cosim.machine.speed import rad_per_s_to_rpm

MAPS = Path(__file__).resolve().parent / "maps"


def probe_pair(probe: Path, **coupling) -> dict:
    """'plant' reports the time; 'controller' samples it; the plant reports which sample it used."""
    return {
        "fmus": {"controller": {"path": str(probe)}, "plant": {"path": str(probe)}},
        "connections": {"plant.clock": "controller.u", "controller.y": "plant.u"},
        "coupling": {"order": ["controller", "plant"], **coupling},
    }


def run_probes(probe: Path, mode: str, steps: int = 50, h: float = 1e-3, t0: float = 0.0, **kwargs):
    master = Master(map_from_dict(probe_pair(probe)), coupling=mode, step_size=h, progress=False, **kwargs)
    return master.run(t0 + steps * h, start_time=t0)


@pytest.mark.parametrize("mode, delay", [("jacobi", 2), ("gauss-seidel", 1)])
def test_each_coupling_gives_exactly_its_delay(probe_fmu, mode, delay):
    """plant.y at t_{k+1} is the controller output the plant held during [t_k, t_{k+1}]; it was
    computed from the sample taken at t_{k+1-delay}: Jacobi uses the sample from t_k during
    [t_{k+1}, t_{k+2}], Gauss-Seidel during [t_k, t_{k+1}]."""
    h = 1e-3
    result = run_probes(probe_fmu, mode, h=h)
    k = np.arange(len(result.time))
    j = k - delay  # the sample time index the plant held
    expected = np.where(j >= 1, (j - 1) * h + h, 0.0)  # the clock as the probe computes it: t + h
    np.testing.assert_array_equal(result["plant.y"][delay:], expected[delay:])
    np.testing.assert_array_equal(result.time, k * h)


@pytest.mark.slow
def test_time_grid_has_no_drift_after_a_million_steps(probe_fmu):
    h, t0, n = 1e-4, 0.1, 1_000_000
    result = run_probes(
        probe_fmu,
        "jacobi",
        steps=n,
        h=h,
        t0=t0,
        decimation=1000,
        record={"plant": ["t_start", "clock"], "controller": ["t_start"]},
    )
    rows = np.arange(len(result.time)) * 1000
    # each FMU was called at exactly t0 + k*h (the step before the recorded point)
    np.testing.assert_array_equal(result["plant.t_start"][1:], t0 + (rows[1:] - 1) * h)
    np.testing.assert_array_equal(result.time, t0 + rows * h)
    assert result.time[-1] == t0 + n * h
    assert abs(result["plant.clock"][-1] - (t0 + n * h)) < 1e-12


def user_map(tmp_path: Path, plant_fmu: Path, hysteresis_fmu: Path) -> Path:
    """tests/maps/hysteresis.toml with its FMU paths (dist/, build/test_fmus/ relative to the map)
    pointed at the FMUs under test."""
    text = (MAPS / "hysteresis.toml").read_text()
    for shipped, path in (
        ("../../dist/SRMPlant.fmu", plant_fmu),
        ("../../build/test_fmus/HysteresisController.fmu", hysteresis_fmu),
    ):
        assert f'path = "{shipped}"' in text, shipped
        text = text.replace(f'path = "{shipped}"', f"path = {json.dumps(str(path))}")
    target = tmp_path / "hysteresis.toml"
    target.write_text(text)
    return target


def test_a_user_controller_fmu_drives_the_plant_through_a_map(plant_fmu, hysteresis_fmu, tmp_path):
    """A different controller FMU (current hysteresis, other variable names) through a TOML map:
    the motor turns and holds torque, and the run equals a plain Python loop of the same law."""
    from plant_demo import run as python_loop

    cmap = load_map(user_map(tmp_path, plant_fmu, hysteresis_fmu))
    result = Master(cmap, progress=False).run(0.2)
    reference = python_loop(plant_fmu, 400.0, 6.0, 0.2)
    for name in ("i[1]", "i[2]", "T_e_mean", "theta"):
        np.testing.assert_array_equal(result[f"plant.{name}"][1:], reference[name])
    T = result["plant.T_e_mean"][1000:]
    print(f"hysteresis controller at 400 rpm: mean torque {T.mean():.3f} N.m, min step mean {T.min():.3f}")
    assert T.mean() > 5.0 and T.min() > 2.0

    free = map_from_dict(
        {
            **_toml(MAPS / "hysteresis.toml"),
            "fmus": {
                "plant": {
                    "path": str(plant_fmu),
                    "parameters": {"speed_mode": 0, "pwm_mode": 1},
                    "inputs": {"T_load": 2.0, "omega_set": 0.0},
                },
                "hyst": {"path": str(hysteresis_fmu)},
            },
        }
    )
    spun = Master(free, progress=False).run(0.3)
    print(f"free rotor from standstill, 2 N.m load: {rad_per_s_to_rpm(spun['plant.omega'][-1]):.0f} rpm after 0.3 s")
    # the active load first turns the unpowered rotor back a little; then the motor takes over
    assert rad_per_s_to_rpm(spun["plant.omega"][-1]) > 50.0 and spun["plant.theta"][-1] > 1.0
    assert np.all(spun["plant.omega"][-1000:] > 0.0)


def _toml(path: Path) -> dict:
    from srm_cosim.cosim.connections import tomllib  # tomli on Python 3.10

    return tomllib.loads(path.read_text())


def probe_map(probe: Path, **changes) -> dict:
    data = probe_pair(probe)
    data["connections"] = dict(data["connections"])
    for key, value in changes.items():
        if value is None:
            data["connections"].pop(key, None)
        else:
            data["connections"][key] = value
    return data


@pytest.mark.parametrize(
    "make, message",
    [
        (
            lambda probe: probe_map(probe, **{"plant.clock": "controller.nope"}),
            '"plant.clock" = "controller.nope": controller has no variable \'nope\'',
        ),
        (
            lambda probe: probe_map(probe, **{"plant.clock": None, "plant.u": "controller.u"}),
            "'u' of plant has causality 'input'; the left side must be an output",
        ),
        (
            lambda probe: probe_map(probe, **{"plant.clock": "controller.fail_at"}),
            "'fail_at' of controller has causality 'parameter'; the right side must be an input",
        ),
        (lambda probe: probe_map(probe, **{"plant.clock": None}), "fmus.controller: input 'u' is not connected"),
        (
            lambda probe: probe_map(probe, **{"other.clock": "controller.u", "plant.clock": None}),
            "no FMU named 'other'",
        ),
        (
            lambda probe: {
                **probe_pair(probe),
                "fmus": {"controller": {"path": str(probe)}, "plant": {"path": "/nowhere/X.fmu"}},
            },
            "fmus.plant.path: FMU '/nowhere/X.fmu' does not exist",
        ),
    ],
)
def test_each_map_error_names_the_entry(probe_fmu, make, message):
    data = make(probe_fmu)
    with pytest.raises(MapError) as err:
        Master(map_from_dict(data), progress=False)
    assert message in str(err.value)


def test_type_mismatch_is_an_error(plant_fmu, controller_fmu):
    data = {
        "fmus": {"plant": {"path": str(plant_fmu)}, "ctrl": {"path": str(controller_fmu)}},
        "connections": {"ctrl.strategy": "plant.duty[1]"},
    }
    with pytest.raises(MapError) as err:
        Master(map_from_dict(data), progress=False)
    assert '"ctrl.strategy" = "plant.duty[1]": type mismatch, Integer output to Real input' in str(err.value)


def test_a_unit_into_an_input_without_one_is_a_note_of_the_run_not_a_warning(probe_fmu):
    """The probe's clock [s] feeds u, which declares no unit: nothing to check, so it runs, and the
    run's notes say so once (no warning on every run of the pair)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        master = Master(map_from_dict(probe_pair(probe_fmu)), step_size=1e-3, progress=False)
        result = master.run(0.01)
    note = '"plant.clock" = "controller.u": \'s\' [s] to no unit, passed as it is (the input declares no unit)'
    assert master.notes == [f"connections: {note}"] and result.notes == master.notes
    assert master.conversions == {}


def test_a_failing_fmu_stops_the_run_and_keeps_what_was_recorded(probe_fmu):
    data = probe_pair(probe_fmu)
    data["fmus"]["plant"]["parameters"] = {"fail_at": 0.0255}
    master = Master(map_from_dict(data), step_size=1e-3, progress=False)
    with pytest.raises(SimulationError) as err:
        master.run(0.1)
    text = str(err.value)
    assert "plant: fmi2DoStep returned fmi2Error at t = 0.026 s" in text
    assert "failing on purpose" in text
    kept = err.value.result
    assert kept.failure and len(kept.time) == 27 and kept.time[-1] == pytest.approx(0.026)
    k = np.arange(27)
    np.testing.assert_array_equal(kept["plant.clock"], np.where(k >= 1, (k - 1) * 1e-3 + 1e-3, 0.0))


def test_cli_writes_the_partial_result_of_a_failed_run(probe_fmu, tmp_path):
    data = probe_pair(probe_fmu)
    data["fmus"]["plant"]["parameters"] = {"fail_at": 0.0105}
    data["coupling"]["step_size"] = 1e-3
    cmap = tmp_path / "failing.json"
    cmap.write_text(json.dumps(data))
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "srm_cosim.cli",
            "run",
            "--connections",
            str(cmap),
            "--stop-time",
            "0.05",
            "--step",
            "1e-3",
            "--output",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 1
    assert "plant: fmi2DoStep returned fmi2Error at t = 0.011 s" in proc.stderr
    lines = (out / "plant.csv").read_text().splitlines()
    assert lines[0].startswith('"time","y","clock"') and len(lines) == 1 + 12


def test_scenario_inputs_change_only_where_the_profile_does(probe_fmu):
    data = probe_pair(probe_fmu)
    del data["connections"]["plant.clock"]
    steps = np.where(np.arange(40) < 15, 1.0, 2.5)
    master = Master(map_from_dict(data), step_size=1e-3, progress=False, inputs=[InputSignal("controller", "u", steps)])
    result = master.run(0.04)
    # the controller holds u over [t_k, t_k+h], reports it at t_{k+1}
    np.testing.assert_array_equal(result["controller.y"][1:], steps)
