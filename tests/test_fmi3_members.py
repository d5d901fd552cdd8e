"""FMUs of every version and kind in the master (issue 20): FMI 3.0 Co-Simulation and Model
Exchange FMUs exported by pythonfmu3 (PyPI, a third-party exporter: tests/foreign/*3.py), the
FMI 2.0 Model Exchange plant AveragedPlantME (tests/fmus/averaged_plant_me), mixed with our FMI
2.0 Co-Simulation FMUs in one map.

Checked against independent answers: the FMI 3.0 plant with FMI 3.0 arrays connected by element
gives the FMI 2.0 plant's run (the same model and arithmetic); the FMI 3.0 controller gives the C
controller's run bit for bit; the Model Exchange plants give the Co-Simulation plant's figures;
a bouncing ball with a state event and a time event between communication points follows its
closed-form trajectory (CVODE) and converges at first order (Euler). FMI 1.0 and a malformed FMI
3.0 FMU are refused in one line, an fmi3DoStep flag the master cannot honour is named."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from srm_cosim import locations
from srm_cosim.cli import main
from srm_cosim.cosim.connections import load_map, map_from_dict
from srm_cosim.cosim.master import Master, SimulationError
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
FOREIGN = ROOT / "tests" / "foreign"
DEFAULT_MAP = ROOT / "docs" / "examples" / "default_map.toml"
SAMPLED = ("T_avg", "K_pk", "K_rms", "I_cu")


def _build3(folder: Path, script: str, *extra: str) -> Path:
    """A pythonfmu3 build of tests/foreign/<script> (with project files); skipped when it cannot."""
    pytest.importorskip("pythonfmu3", reason="pythonfmu3 (PyPI, the test extra) builds the FMI 3.0 FMUs")
    folder.mkdir(parents=True, exist_ok=True)
    exporter = shutil.which("pythonfmu3") or str(Path(sys.executable).with_name("pythonfmu3"))
    files = [str(FOREIGN / script), *(str(FOREIGN / f) for f in extra)]
    done = subprocess.run([exporter, "build", "-f", *files, "-d", str(folder)], capture_output=True, text=True)
    built = sorted(folder.glob("*.fmu"))
    if done.returncode != 0 or not built:
        pytest.skip(f"pythonfmu3 cannot build here: {done.stderr.strip()[-300:]}")
    return built[0]


@pytest.fixture(scope="session")
def fmi3(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("fmi3")
    return {
        "plant": _build3(folder / "plant", "srm_plant3.py", "srm_plant.py"),
        "hysteresis": _build3(folder / "hysteresis", "hysteresis3.py"),
        "ball": _build3(folder / "ball", "ball3.py"),
        "flags": _build3(folder / "flags", "flags3.py"),
    }


@pytest.fixture(scope="session")
def fmi2_plant(tmp_path_factory) -> Path:
    """The FMI 2.0 pythonfmu plant of the same model (tests/test_foreign_plant.py builds it)."""
    pytest.importorskip("pythonfmu", reason="pythonfmu (PyPI, the test extra) builds the FMI 2.0 plant")
    from test_foreign_plant import _build

    return _build(tmp_path_factory.mktemp("fmi2_plant"), {})


def plant_map(folder: Path, plant: Path, solver: str | None = None) -> Path:
    """A copy of docs/examples/default_map.toml with the plant swapped (it has speed_mode, not
    SRMPlant's pwm_mode), and a solver line for a Model Exchange plant."""
    text = DEFAULT_MAP.read_text().replace("../../dist/SRMPlant.fmu", str(plant))
    text = text.replace("../../dist/DPTCController.fmu", str(ROOT / "dist" / "DPTCController.fmu"))
    entry = "parameters = { speed_mode = 0 }" + (f"\nsolver = {solver}" if solver else "")
    text = text.replace("parameters = { pwm_mode = 1, speed_mode = 0 }", entry)
    path = folder / "map.toml"
    path.write_text(text)
    return path


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_clean_run_with_sampled_figures(code: int, out: str, err: str) -> None:
    assert code == 0, err
    assert "Traceback" not in out + err and "internal error" not in err and "warning" not in err.lower()
    figures = next(line for line in out.splitlines() if "T_avg" in line)
    assert figures.count("(sampled)") == 4 and all(f"{n} " in figures for n in SAMPLED), figures


def trace(result, fmu: str) -> np.ndarray:
    signals = result.of(fmu)
    return np.column_stack([np.asarray(v, dtype=float) for v in signals.values()])


# ------------------------------------------------------------------ FMI 3.0 Co-Simulation
def test_an_fmi3_plant_runs_with_a_copy_of_the_default_map(capsys, tmp_path, fmi3):
    out_dir = tmp_path / "out"
    code, out, err = run_cli(
        capsys,
        "run",
        "--connections",
        str(plant_map(tmp_path, fmi3["plant"])),
        "--stop-time",
        "0.3",
        "--output",
        str(out_dir),
    )
    assert_clean_run_with_sampled_figures(code, out, err)
    assert "FMUs: plant SRMPlant3" in out
    assert "note: kernel python: plant (FMI 3.0 Co-Simulation) stepped through Python" in out  # its arrays
    assert (out_dir / "drive.png").stat().st_size > 10_000
    header = (out_dir / "plant.csv").read_text().splitlines()[0]
    assert '"i[1]","i[2]","i[3]"' in header  # the array's elements, named as the map names them


def test_fmi3_arrays_by_element_give_the_fmi2_plants_run(tmp_path, fmi3, fmi2_plant):
    """The same model, exported by pythonfmu (FMI 2.0 scalars) and pythonfmu3 (FMI 3.0 arrays
    duty[3], i[3]): the closed loops agree to the current inversion's Newton tolerance (each
    plant starts its Newton iteration from its own guess and stops at a step below 1e-12 A)."""
    runs = {}
    for name, plant in (("fmi2", fmi2_plant), ("fmi3", fmi3["plant"])):
        folder = tmp_path / name
        folder.mkdir()
        runs[name] = run_drive(Scenario(stop_time=0.3), cmap=load_map(plant_map(folder, plant)), progress=False)
    for fmu in ("plant", "controller"):
        a, b = trace(runs["fmi2"].result, fmu), trace(runs["fmi3"].result, fmu)
        assert a.shape == b.shape
        assert np.max(np.abs(a - b)) < 1e-9, fmu  # measured 9e-14
    assert runs["fmi3"].figures.T_avg == pytest.approx(runs["fmi2"].figures.T_avg, rel=1e-9)


def test_an_fmi3_controller_gives_the_c_controllers_run_bit_for_bit(tmp_path, fmi3):
    """tests/foreign/hysteresis3.py is tests/fmus/hysteresis in Python, operation for operation:
    with our plant the FMI 3.0 controller (arrays, a Boolean array and an Int32 output) and the
    C FMI 2.0 one give the same bits. Its Boolean and Int32 outputs are recorded as integers."""
    source = (ROOT / "tests" / "maps" / "hysteresis.toml").read_text()
    source = source.replace("../../dist/", str(ROOT / "dist") + "/")
    results = {}
    for name, controller in (("c", locations.test_fmu_path("HysteresisController")), ("fmi3", fmi3["hysteresis"])):
        text = source.replace("../../build/test_fmus/HysteresisController.fmu", str(controller))
        (tmp_path / f"{name}.toml").write_text(text)
        results[name] = Master(load_map(tmp_path / f"{name}.toml")).run(0.05)
    assert np.array_equal(trace(results["c"], "plant"), trace(results["fmi3"], "plant"))
    hyst = results["fmi3"].of("hyst")
    gates = np.column_stack([hyst[f"gate[{p}]"] for p in (1, 2, 3)])
    assert np.array_equal(gates, np.column_stack([results["c"].of("hyst")[f"gate[{p}]"] for p in (1, 2, 3)]))
    conducting = np.column_stack([np.asarray(hyst[f"conducting[{p}]"]) for p in (1, 2, 3)])
    assert np.array_equal(conducting, (gates > 0).astype(conducting.dtype))
    changes = np.sum(np.diff((gates > 0).astype(int), axis=0) != 0, axis=1)  # counted independently
    assert np.array_equal(np.asarray(hyst["commutations"])[1:], np.cumsum(changes) + hyst["commutations"][0])
    assert results["fmi3"].kernel == "python" and results["c"].kernel in ("native", "python")


@pytest.mark.parametrize("kernel", ["native", "python"])
def test_an_fmi3_do_step_that_asks_to_terminate_is_refused_with_a_message(tmp_path, fmi3, kernel):
    """The same refusal, the same message and the same points kept whether the native kernel (it
    steps an FMI 3.0 member of Float64 scalars through fmi3DoStep itself) or Python steps it."""
    cmap = map_from_dict(
        {"fmus": {"f": {"path": str(fmi3["flags"]), "parameters": {"flag": 0, "t_flag": 0.005}}}}, base_dir=tmp_path
    )
    with pytest.raises(SimulationError) as caught:
        Master(cmap, step_size=1e-3, kernel=kernel).run(0.02)
    assert caught.value.result.kernel == kernel
    text = str(caught.value)
    assert "fmi3DoStep returned fmi3Error at t = 0.005 s" in text and "returned terminateSimulation" in text
    assert "without Event Mode or early return" in text
    steps = caught.value.result.of("f")["steps"]
    assert list(steps) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]  # what was recorded before it is kept


# ------------------------------------------------------------------ Model Exchange
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_a_model_exchange_plant_runs_names_its_solver_and_reruns_bit_identically(capsys, tmp_path, fmi3, version):
    plant = locations.test_fmu_path("AveragedPlantME") if version == "2.0" else fmi3["plant"]
    cmap = plant_map(tmp_path, plant, '{ name = "cvode", rtol = 1e-8 }')
    code, out, err = run_cli(
        capsys, "run", "--connections", str(cmap), "--stop-time", "0.3", "--output", str(tmp_path / "o")
    )
    assert_clean_run_with_sampled_figures(code, out, err)
    assert f"note: plant: FMI {version} Model Exchange, integrated by CVODE (SUNDIALS via fmpy: BDF, rtol 1e-08" in out
    assert (tmp_path / "o" / "drive.png").stat().st_size > 10_000
    again = [run_drive(Scenario(stop_time=0.05), cmap=load_map(cmap), progress=False).result for _ in range(2)]
    assert np.array_equal(trace(again[0], "plant"), trace(again[1], "plant"))


def test_the_model_exchange_plants_give_the_co_simulation_plants_figures(tmp_path, fmi3, fmi2_plant):
    """One model three ways: CS (Heun, 10 substeps a step), ME 2.0 in C and ME 3.0 in Python
    under CVODE. The closed loop amplifies the integrators' differences (the controller's
    decisions follow the currents), so the comparison is of the figures of merit: the operating
    point they settle to is the model's, within 0.2 % (measured: 0.01 %)."""
    figures = {}
    for name, plant, solver in (
        ("cs", fmi2_plant, None),
        ("me2", locations.test_fmu_path("AveragedPlantME"), '{ name = "cvode", rtol = 1e-8 }'),
        ("me3", fmi3["plant"], '{ name = "cvode", rtol = 1e-8 }'),
    ):
        folder = tmp_path / name
        folder.mkdir()
        figures[name] = run_drive(
            Scenario(stop_time=0.3), cmap=load_map(plant_map(folder, plant, solver)), progress=False
        ).figures
    for name in ("me2", "me3"):
        for figure in ("T_avg", "I_cu", "i_peak"):
            assert getattr(figures[name], figure) == pytest.approx(getattr(figures["cs"], figure), rel=2e-3), (
                name,
                figure,
            )


def _ball(g: float = 9.81, e: float = 0.8, t_kick: float = 0.3, dv: float = 2.0):
    """The closed-form height and speed of tests/foreign/ball3.py, and its impact time."""
    h_k, v_k = 1 - g * t_kick**2 / 2, -g * t_kick + dv
    s = (v_k + math.sqrt(v_k**2 + 2 * g * h_k)) / g
    impact, v_bounce = t_kick + s, -e * (v_k - g * s)

    def exact(t: float) -> tuple[float, float]:
        if t < t_kick - 1e-12:
            return 1 - g * t * t / 2, -g * t
        if t < impact:
            s = t - t_kick
            return h_k + v_k * s - g * s * s / 2, v_k - g * s
        s = t - impact
        return v_bounce * s - g * s * s / 2, v_bounce - g * s

    return exact, impact + 2 * v_bounce / g


def _ball_errors(ball: Path, solver: dict, h: float = 1e-4) -> tuple[float, float]:
    cmap = map_from_dict({"fmus": {"ball": {"path": str(ball), "solver": solver}}})
    result = Master(cmap, step_size=h).run(1.0)
    exact, second_impact = _ball()
    rows = result.time < second_impact - h
    expected = np.array([exact(t) for t in result.time[rows]])
    ball = result.of("ball")
    return (
        float(np.max(np.abs(np.asarray(ball["h"])[rows] - expected[:, 0]))),
        float(np.max(np.abs(np.asarray(ball["v"])[rows] - expected[:, 1]))),
    )


def test_state_and_time_events_between_communication_points_follow_the_closed_form(fmi3):
    """The kick (a time event, at 0.3 s) and the impact (a state event, at 0.5547 s, between two
    points) change the ball's speed; CVODE at rtol 1e-10 stays within 1e-8 m and 3e-8 m/s of the
    closed form (measured 1e-9 and 3e-9: no restart between events, the member has no inputs)."""
    dh, dv = _ball_errors(fmi3["ball"], {"name": "cvode", "rtol": 1e-10})
    assert dh < 1e-8 and dv < 3e-8, (dh, dv)


@pytest.mark.slow
def test_forward_euler_has_its_known_error_and_converges_through_the_events(fmi3):
    """Before the kick the ball is the linear case h'' = -g, whose Euler solution is known in
    closed form: v exact, h = 1 - g t^2/2 + g t step/2. Through the events (each located at the
    end of an Euler step) the error still falls with the step."""
    g, errors = 9.81, []
    for step in (2e-5, 1e-5):
        cmap = map_from_dict({"fmus": {"ball": {"path": str(fmi3["ball"]), "solver": {"name": "euler", "step": step}}}})
        result = Master(cmap, step_size=1e-4).run(1.0)
        t, ball = result.time, result.of("ball")
        before = t < 0.3 - 1e-9
        np.testing.assert_allclose(ball["v"][before], -g * t[before], rtol=0, atol=1e-12)
        np.testing.assert_allclose(ball["h"][before], 1 - g * t[before] ** 2 / 2 + g * t[before] * step / 2, atol=1e-12)
        errors.append(_ball_errors(fmi3["ball"], {"name": "euler", "step": step}))
    assert all(fine < 0.75 * coarse for coarse, fine in zip(*errors)), errors


# ------------------------------------------------------------------ refusals
@pytest.fixture(scope="session")
def refused(tmp_path_factory, fmi3) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("refused")
    old = folder / "old.fmu"
    with zipfile.ZipFile(old, "w") as z:
        z.writestr(
            "modelDescription.xml",
            '<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="1.0" modelName="Old" '
            'modelIdentifier="Old" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}" numberOfContinuousStates="0" '
            'numberOfEventIndicators="0"><ModelVariables><ScalarVariable name="x" valueReference="0" '
            'causality="output"><Real/></ScalarVariable></ModelVariables></fmiModelDescription>',
        )
    malformed = folder / "malformed3.fmu"
    with zipfile.ZipFile(fmi3["plant"]) as source, zipfile.ZipFile(malformed, "w") as z:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "modelDescription.xml":  # theta takes i's value reference
                data = data.replace(b'name="theta" valueReference="12"', b'name="theta" valueReference="11"')
            z.writestr(info, data)
    return {"old": old, "malformed": malformed}


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("old", "is FMI 1.0 Model Exchange: the master runs FMI 2.0 or 3.0, Co-Simulation or Model Exchange"),
        ("malformed", "has no valid modelDescription.xml: it refers to value reference 12, which no variable has"),
    ],
)
def test_an_fmi1_and_a_malformed_fmi3_fmu_are_refused_in_one_line(capsys, tmp_path, refused, kind, message):
    path = refused[kind]
    for args in (("--plant", str(path)), ("--connections", str(plant_map(tmp_path, path)))):
        code, out, err = run_cli(
            capsys, "run", *args, "--stop-time", "0.01", "--no-plot", "--output", str(tmp_path / "o")
        )
        assert code == 2 and err == f"srm-cosim: FMU '{path}' {message}\n", err


def test_info_shows_version_kind_and_the_drive_signals(capsys, fmi3, refused):
    code, out, _ = run_cli(capsys, "info", str(fmi3["plant"]))
    assert code == 0
    assert "SRMPlant3  (FMI 3.0 Co-Simulation and Model Exchange" in out
    assert "the master runs it as FMI 3.0 Co-Simulation" in out and "5 states, 0 event indicators" in out
    assert "as the plant: 11 of 11, all" in out and "as the controller: 0 of 10, none" in out
    assert "i[2]" in out and "Float64" in out  # the array's elements with their FMI 3.0 type
    code, out, _ = run_cli(capsys, "info", str(fmi3["hysteresis"]))
    assert "as the controller: 0 of 10, none" in out  # its own names: a map wires them (tests/maps/hysteresis.toml)
    code, out, _ = run_cli(capsys, "info", str(refused["old"]))
    assert code == 0 and "the master cannot run it: it runs FMI 2.0 or 3.0" in out


@pytest.mark.parametrize(
    ("solver", "message"),
    [
        ('"rk4"', "fmus.plant.solver: expected one of 'cvode', 'euler' or a table"),
        ('{ name = "cvode", rtol = -1 }', "fmus.plant.solver.rtol: expected a positive number, got -1"),
        ('{ name = "euler" }', "fmus.plant.solver: euler needs its fixed step"),
        ('{ name = "euler", step = 3e-5 }', "fmus.plant.solver.step: 3e-05 s does not divide the communication step"),
        ('{ name = "cvode", atol = 1 }', "fmus.plant.solver: unknown key(s) ['atol'] for cvode"),
    ],
)
def test_a_bad_solver_entry_is_one_line(capsys, tmp_path, fmi3, solver, message):
    cmap = plant_map(tmp_path, fmi3["plant"], solver)
    code, _, err = run_cli(
        capsys, "run", "--connections", str(cmap), "--stop-time", "0.01", "--no-plot", "--output", str(tmp_path)
    )
    assert code == 2 and message in err and len(err.splitlines()) == 1, err


def test_a_solver_for_a_co_simulation_only_fmu_is_refused(capsys, tmp_path):
    cmap = plant_map(tmp_path, ROOT / "dist" / "SRMPlant.fmu", '"cvode"')
    code, _, err = run_cli(
        capsys, "run", "--connections", str(cmap), "--stop-time", "0.01", "--no-plot", "--output", str(tmp_path)
    )
    assert code == 2 and "is FMI 2.0 Co-Simulation: a solver applies to Model Exchange FMUs only" in err, err


@pytest.mark.parametrize("command", ["export-ssp", "export-fmu"])
def test_the_exports_refuse_what_they_cannot_carry_in_one_line(capsys, tmp_path, fmi3, command):
    """SSP 1.0 components are FMI 2.0 and fmutool's container embeds FMI 2.0 Co-Simulation FMUs:
    an FMI 3.0 or a Model Exchange plant is refused up front, naming it, its kind and why."""
    for plant, kind in (
        (fmi3["plant"], "FMI 3.0 Co-Simulation and Model Exchange"),
        (locations.test_fmu_path("AveragedPlantME"), "FMI 2.0 Model Exchange"),
    ):
        out = tmp_path / ("drive.ssp" if command == "export-ssp" else "drive.fmu")
        code, _, err = run_cli(capsys, command, "--plant", str(plant), str(out))
        assert code == 2 and len(err.splitlines()) == 1, err
        assert f"FMU '{plant}' is {kind}: {command} takes FMI 2.0 Co-Simulation FMUs only" in err
        assert not out.exists()


def test_an_isolated_run_takes_every_kind(capsys, tmp_path, fmi3):
    """--isolate notes each member's calls in the child whatever its kind (it wraps what
    master.open_fmu returns): a run with an FMI 2.0 Model Exchange plant goes through."""
    cmap = plant_map(tmp_path, locations.test_fmu_path("AveragedPlantME"), '"cvode"')
    code, out, err = run_cli(
        capsys,
        "run",
        "--connections",
        str(cmap),
        "--stop-time",
        "0.02",
        "--isolate",
        "--no-plot",
        "--output",
        str(tmp_path / "o"),
    )
    assert code == 0 and "internal error" not in err, err
    assert "integrated by CVODE" in out and (tmp_path / "o" / "plant.csv").is_file()


def test_the_native_kernel_steps_an_fmi3_member_of_float64_scalars_as_python_does(tmp_path, fmi3):
    cmap = map_from_dict(
        {"fmus": {"f": {"path": str(fmi3["flags"]), "parameters": {"t_flag": 1.0}}}}, base_dir=tmp_path
    )
    runs = {kernel: Master(cmap, step_size=1e-3, kernel=kernel).run(0.02) for kernel in ("native", "python")}
    assert runs["native"].kernel == "native" and not runs["native"].notes
    assert np.array_equal(runs["native"].of("f")["steps"], runs["python"].of("f")["steps"])
    assert list(runs["native"].of("f")["steps"]) == [float(k) for k in range(21)]
