"""`srm-cosim run` tells the truth about every run: the header names the FMUs of the map's roles
and what they ran (a swapped-in controller is not "DPTC", held speed applies no load, profiles
are printed step by step), the figures come from the plant role's signals or a message says why
there are none, and a window that is not steady says so; `--window` picks a steady one."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.cli import main
from srm_cosim.cosim.connections import MapError, load_map
from srm_cosim.drive.metrics import figures_of_merit
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Profile, Scenario
from srm_cosim.drive.summary import display_path
from srm_cosim.machine.speed import rad_per_s_to_rpm, rpm_to_rad_per_s
from srm_cosim.traces.compare import read_trace

B = 0.005  # SRMPlant's default friction [N.m.s/rad]
RUN = ["run", "--quiet", "--no-plot"]


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main([*args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def renamed_map(folder: Path, plant: Path, controller: Path, roles: dict[str, str] | None) -> Path:
    """tests/maps/hysteresis.toml's wiring with the FMUs named motor and hyst, held at 400 rpm."""
    data = {
        "fmus": {
            "motor": {
                "path": str(plant),
                "parameters": {"speed_mode": 1, "pwm_mode": 1},
                "inputs": {"T_load": 0.0, "omega_set": rpm_to_rad_per_s(400.0)},
            },
            "hyst": {"path": str(controller), "parameters": {"current_ref": 6.0, "band": 0.2}},
        },
        "connections": {
            **{f"motor.i[{p}]": f"hyst.phase_current[{p}]" for p in (1, 2, 3)},
            "motor.theta": "hyst.rotor_angle",
            **{f"hyst.gate[{p}]": f"motor.duty[{p}]" for p in (1, 2, 3)},
        },
        **({"roles": roles} if roles is not None else {}),
    }
    path = folder / "renamed.json"
    path.write_text(json.dumps(data))
    return path


def figures_line(f) -> str:
    """The figures as `srm-cosim run` prints them, for figures computed here."""
    return (
        f"  T_avg {f.T_avg:.3f} N.m  K_pk {f.K_pk:.1f} %  K_rms {f.K_rms:.2f} %  I_cu {f.I_cu:.4f} A  "
        f"peak current {f.i_peak:.2f} A  speed error {f.speed_error:+.2f} rpm  "
        f"({f.periods} electrical periods, {f.window * 1e3:.1f} ms)"
    )


# ------------------------------------------------------------------------------------ roles
def test_a_swapped_controller_is_named_and_its_figures_come_from_the_plant_role(
    capsys, tmp_path, plant_fmu, hysteresis_fmu, plant_geometry
):
    from plant_demo import run as hysteresis_law

    cmap = renamed_map(tmp_path, plant_fmu, hysteresis_fmu, {"plant": "motor", "controller": "hyst"})
    code, out, err = run_cli(capsys, *RUN, "--connections", str(cmap), "--output", str(tmp_path / "out"))
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == (
        "HysteresisController; held speed 400 rpm (the map's motor.omega_set; the load is not applied at held "
        "speed); carrier PWM; jacobi coupling"
    )
    assert lines[1] == (
        f"  FMUs: plant SRMPlant as motor ({display_path(plant_fmu)}), "
        f"controller HysteresisController as hyst ({display_path(hysteresis_fmu)})"
    )
    assert "DPTC" not in out and "not steady" not in out
    # the figures are the motor's, read back from what the run wrote under the map's name
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["hyst.csv", "motor.csv"]
    motor = read_trace(tmp_path / "out" / "motor.csv")
    period = plant_geometry.electrical_period
    ours = figures_of_merit(motor, period, omega_ref=rpm_to_rad_per_s(400.0))
    assert lines[2] == figures_line(ours)
    # ... and they are the hysteresis law's: the same law as a plain Python loop over the plant
    law = figures_of_merit(hysteresis_law(plant_fmu, 400.0, 6.0, 0.225), period, omega_ref=rpm_to_rad_per_s(400.0))
    assert ours.T_avg == pytest.approx(law.T_avg, rel=2e-3) and ours.T_avg > 6.0
    assert ours.I_cu == pytest.approx(law.I_cu, rel=2e-3)


def test_renamed_fmus_without_roles_have_no_plant_role_and_still_write_their_traces(
    capsys, tmp_path, plant_fmu, hysteresis_fmu
):
    cmap = renamed_map(tmp_path, plant_fmu, hysteresis_fmu, None)
    code, out, err = run_cli(capsys, *RUN, "--connections", str(cmap), "--output", str(tmp_path / "out"))
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("no controller role; the scenario's speed and load reach no FMU")
    assert lines[1] == (
        f"  FMUs: SRMPlant as motor ({display_path(plant_fmu)}, no role), "
        f"HysteresisController as hyst ({display_path(hysteresis_fmu)}, no role)"
    )
    assert lines[2] == '  figures of merit: no plant role in the map ([roles] plant = "<FMU>"; FMUs: hyst, motor)'
    assert "T_avg" not in out and "too short" not in out
    assert len(read_trace(tmp_path / "out" / "motor.csv")["time"]) == 2251  # 0.225 s at 10 kHz, with t = 0
    assert (tmp_path / "out" / "hyst.csv").is_file()


def test_a_plant_role_without_the_figures_outputs_is_named(capsys, tmp_path, plant_fmu, hysteresis_fmu):
    cmap = renamed_map(tmp_path, plant_fmu, hysteresis_fmu, {"plant": "hyst", "controller": "motor"})
    code, out, err = run_cli(capsys, *RUN, "--connections", str(cmap), "--output", str(tmp_path))
    assert code == 0, err
    assert out.splitlines()[2] == (
        "  figures of merit: the plant (hyst, HysteresisController) has no outputs 'theta', 'omega', 'T_e', "
        "'i[1]', 'i[2]', 'i[3]' (nor the step statistics 'T_e_mean', 'T_e_min', 'T_e_max', 'T_e_sq_mean', "
        "'i_sq_mean'): no figure can be computed"
    )
    # an output the plant has but the run did not record is named as such; the figures it allows
    # are computed (I_cu exact from i_sq_mean), the torque figures are absent
    keep = [v for v in ("theta", "omega", "T_e_mean", "T_e_min", "T_e_sq_mean", "i_sq_mean", "i[1]", "i[2]", "i[3]")]
    run = run_drive(Scenario(stop_time=0.2), record={"plant": keep}, progress=False)
    assert run.figures is not None and run.figures.sampled == ()
    assert math.isnan(run.figures.K_pk) and math.isfinite(run.figures.I_cu)
    assert (
        "figures of merit: no T_avg, K_pk, K_rms: the plant (plant, SRMPlant) did not record 'T_e', 'T_e_max'"
        in run.result.notes
    )


@pytest.mark.parametrize(
    "roles, message",
    [
        (
            {"plant": "motr", "controller": "hyst"},
            "roles.plant = \"motr\": no FMU named 'motr' in the map (FMUs: hyst, motor)",
        ),
        ({"plant": "motor", "drive": "hyst"}, "roles.drive: unknown role; expected plant or controller"),
        ({"plant": "motor", "controller": "motor"}, "roles: 'motor' cannot be both the plant and the controller"),
        ({"plant": 3}, "roles.plant: expected the name of an FMU of the map, got 3"),
    ],
)
def test_a_role_that_names_no_fmu_of_the_map_is_exit_2_naming_the_entry(
    capsys, tmp_path, plant_fmu, hysteresis_fmu, roles, message
):
    cmap = renamed_map(tmp_path, plant_fmu, hysteresis_fmu, roles)
    with pytest.raises(MapError, match="^roles"):
        load_map(cmap)
    code, out, err = run_cli(capsys, *RUN, "--connections", str(cmap), "--output", str(tmp_path))
    assert code == 2 and out == ""
    assert err.strip().splitlines() == [f"srm-cosim: {err.strip().removeprefix('srm-cosim: ')}"]
    assert message in err


def test_the_default_map_declares_its_roles():
    cmap = load_map(Path(__file__).resolve().parents[1] / "docs" / "examples" / "default_map.toml")
    assert cmap.roles == {"plant": "plant", "controller": "controller"}
    assert (cmap.fmu_of("plant"), cmap.fmu_of("controller")) == ("plant", "controller")


# ------------------------------------------------------------------------------------ the header
def test_held_speed_says_the_load_is_not_applied_and_holds_the_speed(capsys, tmp_path):
    code, out, err = run_cli(capsys, *RUN, "--speed-mode", "held", "--stop-time", "0.02", "--output", str(tmp_path))
    assert code == 0, err
    assert out.splitlines()[0] == (
        "DPTC; held speed 400 rpm (speed loop; the load is not applied at held speed); carrier PWM; jacobi coupling"
    )
    plant, controller = read_trace(tmp_path / "plant.csv"), read_trace(tmp_path / "controller.csv")
    np.testing.assert_allclose(rad_per_s_to_rpm(plant["omega"]), 400.0, rtol=1e-12)
    # with no load and no speed error the loop's T_ref stays at its preload: 5 N.m plus friction
    np.testing.assert_allclose(controller["T_ref"], 5.0 + B * rpm_to_rad_per_s(400.0), rtol=1e-9)


@pytest.mark.parametrize(
    "options, title",
    [
        (
            ["--speed-mode", "held", "--control-mode", "torque"],
            "DPTC; held speed 400 rpm; torque control, T_ref = load 5 N.m (no load torque at held speed); "
            "carrier PWM; jacobi coupling",
        ),
        (
            ["--control-mode", "torque"],
            "DPTC; torque control, T_ref = load 5 N.m; free speed from 400 rpm; load 5 N.m; carrier PWM; "
            "jacobi coupling",
        ),
    ],
)
def test_torque_control_is_named_and_its_T_ref_is_the_load(capsys, tmp_path, options, title):
    code, out, err = run_cli(capsys, *RUN, *options, "--stop-time", "0.02", "--output", str(tmp_path))
    assert code == 0, err
    assert out.splitlines()[0] == title
    np.testing.assert_array_equal(read_trace(tmp_path / "controller.csv")["T_ref"][1:], 5.0)


def test_a_load_profile_is_printed_with_every_value(capsys, tmp_path):
    code, out, err = run_cli(capsys, *RUN, "--load", "0:2,0.1:8,0.2:3", "--stop-time", "0.3", "--output", str(tmp_path))
    assert code == 0, err
    assert out.splitlines()[0] == (
        "DPTC; speed 400 rpm (speed loop); load 2 N.m, 8 N.m from 0.1 s, 3 N.m from 0.2 s; carrier PWM; jacobi coupling"
    )
    assert "the load changes inside it (2 -> 8 N.m at 0.1 s, 8 -> 3 N.m at 0.2 s)" in out


def test_a_csv_profile_is_named_by_its_file_and_range(capsys, tmp_path):
    profile = tmp_path / "speed.csv"
    profile.write_text("time,speed\n0,300\n0.1,300\n0.15,450\n")
    code, out, err = run_cli(capsys, *RUN, "--speed", str(profile), "--stop-time", "0.02", "--output", str(tmp_path))
    assert code == 0, err
    assert out.splitlines()[0].startswith(
        f"DPTC; speed 300..450 rpm from {profile} over 0..0.15 s (speed loop); load 5 N.m;"
    )


def test_a_method_set_by_name_is_the_method_named(capsys, tmp_path):
    code, out, err = run_cli(
        capsys, *RUN, "--set", "controller.method=1", "--stop-time", "0.02", "--output", str(tmp_path)
    )
    assert code == 0, err
    assert out.startswith("DITC; speed 400 rpm (speed loop)")


# ------------------------------------------------------------------------------------ steady or not
STEP = ["--speed", "0:300,0.15:500", "--stop-time", "0.3"]


def test_a_step_inside_the_window_is_not_steady_and_a_window_after_it_is(capsys, tmp_path, plant_geometry):
    code, out, err = run_cli(capsys, *RUN, *STEP, "--output", str(tmp_path / "default"))
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == "DPTC; speed 300 rpm, 500 rpm from 0.15 s (speed loop); load 5 N.m; carrier PWM; jacobi coupling"
    warning = next(line for line in lines if "not steady" in line)
    assert warning.startswith("  not steady over the window 0.")
    assert "the speed reference changes inside it (300 -> 500 rpm at 0.15 s)" in warning
    assert "the mean speed error" in warning and "T_ref drifts" in warning
    hint = lines[lines.index(warning) + 1]
    suggested = re.match(
        r"  for figures of a steady part: --window (\S+) \(the first window after the last change", hint
    )
    assert suggested, hint
    # issue 22, item 9: the hint used to say "after the last change at 0.15 s", whose window
    # 0.15:0.3 is not steady (the speed drifts 366..500 rpm): the window it names now is steady
    t0, t1 = map(float, suggested.group(1).split(":"))
    assert 0.15 < t0 < 0.3 and t1 == 0.3
    code, out, err = run_cli(capsys, *RUN, *STEP, "--window", suggested.group(1), "--output", str(tmp_path / "hinted"))
    assert code == 0 and "not steady" not in out, out
    code, out, err = run_cli(capsys, *RUN, *STEP, "--window", "0.15:0.3", "--output", str(tmp_path / "early"))
    assert "not steady" in out and f"--window {suggested.group(1)} " in out  # it names the steady one, not 0.15
    code, out, err = run_cli(capsys, *RUN, "--speed", "0:300,0.15:500", "--stop-time", "0.2", "--output", str(tmp_path))
    assert "no steady window of 4 electrical periods after the last change at 0.15 s" in out  # too short a run

    code, out, err = run_cli(capsys, *RUN, *STEP, "--window", "0.22:0.3", "--output", str(tmp_path / "after"))
    assert code == 0, err
    assert "not steady" not in out and "--window T0:T1" not in out
    # the figures over the window: independently, the recorded rows inside [0.22, 0.3] s as a run
    # of their own, whose whole periods from its start (settle_fraction 0) are the window's
    plant = read_trace(tmp_path / "after" / "plant.csv")
    inside = (plant["time"] >= 0.22 - 1e-12) & (plant["time"] <= 0.3 + 1e-12)
    part = {name: values[inside] for name, values in plant.items()}
    expected = figures_of_merit(
        part, plant_geometry.electrical_period, omega_ref=rpm_to_rad_per_s(500.0), settle_fraction=0.0
    )
    assert figures_line(expected) in out.splitlines()
    assert expected.periods >= 4 and expected.T_avg == pytest.approx(5.0 + B * rpm_to_rad_per_s(500.0), rel=0.02)
    run = run_drive(
        Scenario(speed=Profile.parse("0:300,0.15:500", "--speed"), stop_time=0.3), window=(0.22, 0.3), progress=False
    )
    assert run.figures == expected


@pytest.mark.parametrize(
    "options, message",
    [
        (["--window", "0.2"], "argument --window: expected T0:T1 in seconds, e.g. 0.1:0.3, got '0.2'"),
        (["--window", "a:b"], "argument --window: expected T0:T1 in seconds, e.g. 0.1:0.3, got 'a:b'"),
        (["--window", "0.2:0.1"], "argument --window: expected 0 <= T0 < T1, got '0.2:0.1'"),
        (["--window=-0.1:0.2"], "argument --window: expected 0 <= T0 < T1, got '-0.1:0.2'"),
        (["--window", "0:inf"], "argument --window: expected T0:T1 in seconds, e.g. 0.1:0.3, got '0:inf'"),
        (["--window", "0.1:0.5"], "--window 0.1:0.5: ends after the run's stop time, 0.3 s"),
        (["--window", "0.1:0.3", "--decimation", "2"], "--window 0.1:0.3: the figures need every step recorded"),
        # 10 ms, two thirds of a 500 rpm period (15 ms): no whole period fits
        (["--window", "0.29:0.3"], "--window 0.29:0.3: [0.29, 0.3] s holds 0 whole electrical periods; 4 are needed"),
    ],
)
def test_each_window_fault_is_exit_2_naming_the_option(capsys, tmp_path, options, message):
    try:
        code, out, err = run_cli(capsys, *RUN, *STEP, *options, "--output", str(tmp_path))
    except SystemExit as exc:  # argparse's own exit
        code, err = exc.code, capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and message in err, err


def test_the_default_window_of_a_steady_run_is_steady(capsys, tmp_path):
    """The rule keeps quiet where the figures are the operating point's (DITC at 200 rpm has the
    largest steady speed error measured, +2.0 rpm, under the 3 rpm floor)."""
    code, out, err = run_cli(capsys, *RUN, "--method", "ditc", "--speed", "200", "--output", str(tmp_path))
    assert code == 0, err
    assert "speed error +2.02 rpm" in out and "not steady" not in out


def test_a_start_from_standstill_is_not_steady_by_its_speed_and_its_error(capsys, tmp_path):
    """Nothing changes inside the window and T_ref holds at the load plus friction, but the slow
    speed loop has not caught up: -32 rpm after 0.225 s, beyond 1 % of 400 rpm, still rising."""
    code, out, err = run_cli(capsys, *RUN, "--no-operating-point", "--output", str(tmp_path))
    assert code == 0, err
    warning = next(line for line in out.splitlines() if "not steady" in line)
    error, drift = warning.split(": ", 1)[1].split("; ")
    assert error.startswith("the mean speed error -32.")
    assert error.endswith("rpm exceeds 4 rpm (1 % of the reference, at least 3 rpm)")
    assert drift.startswith("the speed drifts: its means per electrical period span 36")


def test_torque_control_at_free_speed_is_not_steady_as_friction_slows_the_rotor(capsys, tmp_path):
    """T_ref = load leaves the friction B*omega (0.21 N.m at 400 rpm) uncompensated: the rotor
    slows through the window. No speed reference, so no speed error; T_ref itself holds."""
    code, out, err = run_cli(capsys, *RUN, "--control-mode", "torque", "--output", str(tmp_path))
    assert code == 0, err
    assert "speed error n/a (no speed reference)" in out
    warning = next(line for line in out.splitlines() if "not steady" in line)
    reasons = warning.split(": ", 1)[1].split("; ")
    assert len(reasons) == 1 and reasons[0].startswith("the speed drifts: its means per electrical period span 3")
    omega = read_trace(tmp_path / "plant.csv")["omega"]
    assert np.all(np.diff(omega[1000:]) < 0)  # slowing all along, not a ripple
