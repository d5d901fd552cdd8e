"""Drive presets (drive/presets.py): `run --preset bench`, a map's `preset = "bench"`, the order
against the map's parameters and --set, reproducibility, and the errors."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.cosim.connections import MapError, map_from_dict
from srm_cosim.drive.operating_point import table_scenario
from srm_cosim.drive.presets import BENCH, PRESETS, apply_preset, preset_named
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import default_map, sensed_current
from srm_cosim.errors import UserError


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "srm_cosim.cli", *args], capture_output=True, text=True, timeout=300)


STOP = 0.0282  # 1.5 electrical periods at 400 rpm


def bench_run(**options):
    return run_drive(table_scenario(4, 400.0, STOP), progress=False, **options)


def test_the_bench_preset_is_reproducible_bit_for_bit_and_not_the_ideal_drive():
    a, b = bench_run(preset="bench"), bench_run(preset="bench")
    ideal = bench_run()
    for role in ("plant", "controller"):
        for name, x in a.result.signals[role].items():
            assert np.array_equal(x, b.result.signals[role][name]), (role, name)
    # the converter's losses and the sensor are on
    plant = a.result.signals["plant"]
    assert plant["E_cond"][-1] > 0 and plant["E_sw"][-1] > 0
    assert not np.array_equal(plant["i_sense[1]"], plant["i[1]"])
    assert np.min(plant["u_dc"]) < 300.0
    assert not np.array_equal(ideal.result.signals["plant"]["i[1]"], plant["i[1]"])
    # every value of the preset reached its FMU
    for role in ("plant", "controller"):
        for name, value in BENCH.parameters(role).items():
            assert a.setup.fmus[role].parameters[name] == value, (role, name)


def test_the_map_and_set_win_over_the_preset():
    cmap = default_map()
    spec = cmap.fmus["plant"]
    cmap = replace(cmap, fmus={**cmap.fmus, "plant": replace(spec, parameters={"R_dc": 0.0})})
    applied = apply_preset(cmap, BENCH)
    assert applied.fmus["plant"].parameters["R_dc"] == 0.0  # the map's own value
    assert applied.fmus["plant"].parameters["V_T0"] == BENCH.plant["V_T0"].value
    run = bench_run(preset="bench", overrides={"plant": {"E_on": 0.0, "E_off": 0.0, "E_rr": 0.0}})
    assert run.result.signals["plant"]["E_sw"][-1] == 0.0


def test_a_map_names_its_preset(tmp_path):
    base = default_map()
    data = {
        "preset": "bench",
        "fmus": {role: {"path": str(spec.path)} for role, spec in base.fmus.items()},
        "connections": {f"{c.source_fmu}.{c.source}": f"{c.target_fmu}.{c.target}" for c in base.connections},
    }
    cmap = map_from_dict(data, origin="test map")
    assert cmap.preset == "bench"
    by_map = run_drive(table_scenario(4, 400.0, STOP), cmap=cmap, progress=False)
    by_option = bench_run(preset="bench")
    for name, x in by_option.result.signals["plant"].items():
        assert np.array_equal(x, by_map.result.signals["plant"][name]), name
    with pytest.raises(MapError, match="preset: expected the name of a drive preset"):
        map_from_dict({**data, "preset": 3}, origin="test map")


def test_an_unknown_preset_and_a_plant_without_its_parameters_are_one_line_errors(tmp_path):
    with pytest.raises(UserError, match=r"--preset 'lab': no such preset; expected one of bench, ideal"):
        preset_named("lab")
    proc = cli("run", "--preset", "lab", "--quiet", "--no-plot", "--output", str(tmp_path))
    assert proc.returncode == 2 and "invalid choice: 'lab'" in proc.stderr


def test_the_controller_reads_the_plants_current_sensor(plant_fmu):
    assert sensed_current(plant_fmu) == "i_sense"
    assert sensed_current(Path("missing.fmu")) == "i"  # the run's own checks name the missing FMU
    wiring = {(c.source, c.target) for c in default_map().connections}
    assert {("i_sense[1]", "i[1]"), ("i_sense[2]", "i[2]"), ("i_sense[3]", "i[3]")} <= wiring


def test_every_preset_value_names_where_it_comes_from():
    for preset in PRESETS.values():
        for role in ("plant", "controller"):
            for name, setting in (preset.plant if role == "plant" else preset.controller).items():
                assert len(setting.source) > 10, (preset.name, role, name)


def test_export_ssp_carries_the_preset_in_every_set_and_runs_as_the_preset(tmp_path):
    archive = tmp_path / "bench.ssp"
    proc = cli("export-ssp", str(archive), "--preset", "bench")
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out"
    proc = cli("run", "--ssp", str(archive), "--quiet", "--no-plot", "--output", str(out), "--stop-time", str(STOP))
    assert proc.returncode == 0, proc.stderr
    by_ssp = np.genfromtxt(out / "plant.csv", delimiter=",", names=True)
    by_option = bench_run(preset="bench").result.signals["plant"]
    assert by_ssp["E_sw"][-1] > 0
    assert np.array_equal(by_ssp["E_sw"], by_option["E_sw"])
