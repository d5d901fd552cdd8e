"""`srm-cosim` never lies and never crashes: every user error is exit 2 with one line that names
the option, FMU, variable or file, the value and what is expected; nothing asked for is dropped
silently; random argument vectors never give a traceback (hypothesis)."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from srm_cosim.cli import main


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "srm_cosim.cli", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def broken_fmus(tmp_path_factory, plant_fmu) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("broken")
    truncated = folder / "truncated.fmu"
    truncated.write_bytes(plant_fmu.read_bytes()[:20000])
    no_description = folder / "no_description.fmu"
    with zipfile.ZipFile(no_description, "w") as z:
        z.writestr("readme.txt", "no model description here")
    bad_xml = folder / "bad_xml.fmu"
    with zipfile.ZipFile(bad_xml, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription")
    return {"truncated": truncated, "no_description": no_description, "bad_xml": bad_xml}


RUN = ["run", "--quiet", "--no-plot", "--stop-time", "0.01"]


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["run", "--set", "plant.Udc=300"],
            "--set plant.Udc=300: plant (SRMPlant) has no variable 'Udc'; did you mean U_dc?",
        ),
        (
            ["run", "--set", "motor.U_dc=300"],
            "--set motor.U_dc: no FMU named 'motor' in this run (FMUs: controller, plant)",
        ),
        (["run", "--set", "plant.U_dc=abc"], "--set plant.U_dc: expected a finite number (Real), got 'abc'"),
        (
            ["run", "--set", "controller.method=2.5"],
            "--set controller.method: expected a whole number (Integer), got 2.5",
        ),
        (["run", "--set", "plant.i[1]=3"], "'i[1]' is an output of plant; only parameters and inputs can be set"),
        (["run", "--set", "plant"], "--set plant: expected <fmu>.<variable>=<value>"),
        (["run", "--step", "0"], "argument --step: expected a number of seconds > 0, got '0'"),
        (["run", "--stop-time", "0"], "argument --stop-time: expected a number of seconds > 0, got '0'"),
        (["run", "--stop-time", "-0.1"], "argument --stop-time: expected a number of seconds > 0, got '-0.1'"),
        (["run", "--decimation", "0"], "argument --decimation: expected a whole number of steps > 0, got '0'"),
        (["table", "--speeds", "-5"], "argument --speeds: expected a number of rpm > 0, got '-5'"),
        (["run", "--load", "-5"], "--load: the load opposes the rotation: expected values >= 0 N.m, got -5 N.m"),
        (["run", "--speed", "-400"], "--speed: the drive turns forward only: expected values >= 0 rpm, got -400 rpm"),
        (["run", "--speed", "0:200,x"], "--speed: 'x' is not <time>:<value>"),
        (["run", "--speed", "nan"], "--speed: expected finite times and values, got nan"),
        (["run", "--load", "0:1,inf:2"], "--load: expected finite times and values, got 0:1,inf:2"),
        (["run", "--method", "xyz"], "unknown method 'xyz'"),
        (["run", "--set", "plant.T_load=3"], "--set plant.T_load: this input follows the scenario's speed or load"),
        (
            ["run", "--set", "controller.theta_on=2.0"],
            "controller: fmi2ExitInitializationMode: parameter 'theta_on' = 2 rad (114.592 deg) is outside "
            "[0, 0.392699) rad (0..22.5 deg: unaligned to aligned)",
        ),
        (
            ["run", "--set", "controller.theta_off=0.01"],
            "parameter 'theta_off' = 0.01 rad (0.572958 deg) is outside (0.0349066, 0.558505] rad (2..32 deg",
        ),
    ],
)
def test_each_user_error_is_one_line_naming_the_thing(args, message):
    proc = cli(*args, "--quiet") if args[0] == "table" else cli(*args)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()], proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    "kind, message",
    [
        ("truncated", "is not a zip archive (expected an .fmu file)"),
        ("no_description", "has no valid modelDescription.xml"),
        ("bad_xml", "has no valid modelDescription.xml"),
    ],
)
@pytest.mark.parametrize("command", ["run", "info"])
def test_a_corrupt_fmu_is_named_not_a_traceback(broken_fmus, kind, message, command):
    path = str(broken_fmus[kind])
    proc = cli("run", "--plant", path, "--quiet") if command == "run" else cli("info", path)
    assert proc.returncode == 2 and f"FMU '{path}' {message}" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_method_is_refused_for_a_controller_that_has_none(hysteresis_fmu, plant_fmu):
    proc = cli("run", "--method", "ditc", "--controller", str(hysteresis_fmu), "--plant", str(plant_fmu))
    assert proc.returncode == 2
    assert "--method ditc: the controller (HysteresisController) has no 'method' parameter to select" in proc.stderr


def test_debug_shows_the_traceback():
    proc = cli("--debug", "run", "--set", "plant.Udc=300")
    assert proc.returncode != 0 and "Traceback" in proc.stderr and "MapError" in proc.stderr


def test_a_closed_pipe_is_not_an_error():
    """`srm-cosim run | head -1`: the reader leaves early; no BrokenPipeError traceback."""
    run = subprocess.Popen(
        [sys.executable, "-m", "srm_cosim.cli", *RUN, "--output", "/tmp/srm_cli_pipe"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert run.stdout is not None and run.stderr is not None
    run.stdout.close()  # before the command writes anything
    errors = run.stderr.read().decode()
    assert run.wait(timeout=300) == 0 and "Traceback" not in errors, errors


def test_run_help_gives_every_option_a_unit_or_choice_and_its_default():
    text = cli("run", "--help").stdout
    for option, shown in [
        ("--speed", "[rpm]"),
        ("--load", "[N.m]"),
        ("--stop-time", "[s]"),
        ("--step", "(default: 0.0001)"),
        ("--plant", "(default: "),
        ("--coupling", "{jacobi,gauss-seidel}"),
        ("--output", "(default: results)"),
    ]:
        assert option in text and shown in text, (option, shown)


# ---- property: whatever the arguments, a user gets an exit code and at most one line, never a traceback
OPTION_VALUES = {
    "--method": st.sampled_from(["dptc", "ditc", "pwm-ditc", "fcs-mptc", "3", "9", "", "DPTC", "x"]),
    "--speed": st.sampled_from(["400", "0", "-1", "200:1", "0:300,0.005:500", "abc", "1e9", "nan", "inf"]),
    "--load": st.sampled_from(["5", "0", "-3", "0:1,0.005:4", "", "1e3", "nan"]),
    "--step": st.sampled_from(["1e-4", "2e-4", "0", "-1", "x", "1e-3", "nan"]),
    "--coupling": st.sampled_from(["jacobi", "gauss-seidel", "both"]),
    "--pwm": st.sampled_from(["carrier", "average", "none"]),
    "--speed-mode": st.sampled_from(["free", "held", "fast"]),
    "--control-mode": st.sampled_from(["speed", "torque", "x"]),
    "--decimation": st.sampled_from(["1", "3", "0", "-2", "1.5"]),
    "--window": st.sampled_from(["0:0.01", "0.002:0.008", "0.1:0.2", "0.01:0", "x", "0:nan", ":"]),
    "--set": st.sampled_from(
        [
            "plant.U_dc=280",
            "plant.R=-1",
            "controller.n_alloc=5",
            "controller.nope=1",
            "x.y=1",
            "plant.U_dc=",
            "=1",
            "controller.method=9",
            "plant.T_pwm=1e-4",
        ]
    ),
}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    options=st.lists(st.sampled_from(sorted(OPTION_VALUES)), max_size=4).flatmap(
        lambda names: st.tuples(*[st.tuples(st.just(n), OPTION_VALUES[n]) for n in names])
    )
)
def test_random_arguments_never_give_a_traceback(options, tmp_path, capsys):
    argv = [*RUN, "--output", str(tmp_path)]
    for name, value in options:
        argv += [f"{name}={value}"]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own exit for a malformed option
        code = exc.code if isinstance(exc.code, int) else 2
    captured = capsys.readouterr()
    assert code in (0, 1, 2), (argv, code, captured.err)
    assert "Traceback" not in captured.err
    if code == 2:
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("srm-cosim"), (argv, captured.err)


def _hysteresis_map(folder: Path, plant_fmu: Path, hysteresis_fmu: Path, hyst_parameters: str) -> Path:
    """tests/maps/hysteresis.toml with the FMUs under test and the given parameters of hyst."""
    text = (Path(__file__).parent / "maps" / "hysteresis.toml").read_text()
    text = text.replace('"../../dist/SRMPlant.fmu"', f'"{plant_fmu}"')
    text = text.replace('"../../build/test_fmus/HysteresisController.fmu"', f'"{hysteresis_fmu}"')
    text = text.replace("parameters = { current_ref = 6.0, band = 0.2 }", f"parameters = {{ {hyst_parameters} }}")
    path = folder / "hysteresis.toml"
    path.write_text(text)
    return path


def test_set_method_on_a_swapped_in_controller_names_what_it_lacks(tmp_path, plant_fmu, hysteresis_fmu):
    cmap = _hysteresis_map(tmp_path, plant_fmu, hysteresis_fmu, "current_ref = 6.0")
    proc = cli("run", "--connections", str(cmap), "--set", "hyst.method=1", "--quiet")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "--set hyst.method=1: hyst (HysteresisController) has no variable 'method'" in proc.stderr


def test_a_map_parameter_of_the_wrong_type_names_the_variable(tmp_path, plant_fmu, hysteresis_fmu):
    cmap = _hysteresis_map(tmp_path, plant_fmu, hysteresis_fmu, 'current_ref = "six"')
    proc = cli("run", "--connections", str(cmap), "--quiet", "--stop-time", "0.01")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "hyst.current_ref: expected a finite number (Real), got 'six'" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("kind", ["file", "under a file"])
def test_an_output_that_is_a_file_is_refused_before_the_run(tmp_path, kind):
    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder")
    output = blocker if kind == "file" else blocker / "sub"
    proc = cli("run", "--output", str(output), "--quiet", "--stop-time", "0.01")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"srm-cosim: --output {output}:") and len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "assignment, source", [("controller.theta=1", "plant.theta"), ("plant.duty[1]=1", "controller.duty[1]")]
)
def test_set_on_an_input_a_connection_feeds_is_refused(assignment, source):
    proc = cli("run", "--set", assignment, "--quiet", "--stop-time", "0.01")
    assert proc.returncode == 2
    assert f"this input is fed by {source} (a connection of the map)" in proc.stderr


def test_an_option_the_map_sets_too_is_refused_naming_the_entry(tmp_path, plant_fmu, hysteresis_fmu):
    """tests/maps/hysteresis.toml holds the plant at 400 rpm with its own omega_set: `--speed 800`
    would run at 400 rpm with the plant started at 800 rpm, so it is refused."""
    cmap = _hysteresis_map(tmp_path, plant_fmu, hysteresis_fmu, "current_ref = 6.0")
    proc = cli("run", "--connections", str(cmap), "--speed", "800", "--quiet")
    assert proc.returncode == 2
    assert "--speed: the map sets plant.omega_set = 41.88790204786391 ([fmus.plant.inputs])" in proc.stderr


def test_set_over_a_map_input_is_what_runs_and_what_is_reported(tmp_path, plant_fmu, controller_fmu):
    """The map gives the speed reference 400 rpm; --set controller.omega_ref makes it 500 rpm: the
    drive runs at 500 rpm and the speed error is taken against 500 rpm, not 400."""
    text = (Path(__file__).parents[1] / "docs" / "examples" / "default_map.toml").read_text()
    text = text.replace('"../../dist/SRMPlant.fmu"', f'"{plant_fmu}"')
    text = text.replace('"../../dist/DPTCController.fmu"', f'"{controller_fmu}"')
    text = text.replace(
        "parameters = { method = 4 }", "parameters = { method = 4 }\ninputs = { omega_ref = 41.88790204786391 }"
    )
    cmap = tmp_path / "map.toml"
    cmap.write_text(text)
    proc = cli(
        "run",
        "--connections",
        str(cmap),
        "--set",
        "controller.omega_ref=52.35987755982988",
        "--speed",
        "500",
        "--quiet",
        "--no-plot",
        "--output",
        str(tmp_path / "out"),
    )
    assert proc.returncode == 2 and "--speed: the map sets controller.omega_ref" in proc.stderr
    proc = cli(
        "run",
        "--connections",
        str(cmap),
        "--set",
        "controller.omega_ref=52.35987755982988",
        "--quiet",
        "--no-plot",
        "--stop-time",
        "0.4",
        "--output",
        str(tmp_path / "out"),
    )
    assert proc.returncode == 0, proc.stderr
    error = float(proc.stdout.split("speed error ")[1].split()[0])
    assert abs(error) < 5.0, proc.stdout  # against 500 rpm; against the map's 400 it would be near +100


def test_fmus_copy_to_a_file_is_refused_naming_the_option(tmp_path):
    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder")
    proc = cli("fmus", "--copy-to", str(blocker))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"srm-cosim: --copy-to {blocker}: is a file, expected a folder for the results"
