"""The native stepping kernel against the Python loop it replaces, bit for bit: every coupling,
decimations that do and do not divide the step count, every kind of scenario input (constant,
steps, a CSV ramp, one value per step), unit conversions with and without an offset, Integer
outputs, a failure mid-run (the same points kept, the same message); the fallback when the kernel
does not load; fmi2Reset and a Session's reused instances against fresh ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from srm_cosim.cosim import kernel as kernel_module
from srm_cosim.cosim.connections import map_from_dict
from srm_cosim.cosim.kernel import KernelUnavailable
from srm_cosim.cosim.master import CHUNK, InputSignal, Master, Session, SimulationError
from srm_cosim.cosim.results import Result
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Profile, Scenario
from srm_cosim.fmi.fmu import Fmu

pytestmark = pytest.mark.physics

if not kernel_module.available()[0]:  # make fmus builds it; without it these tests say so
    pytest.skip(f"native kernel: {kernel_module.available()[1]}", allow_module_level=True)


def assert_identical(a: Result, b: Result) -> None:
    """Same points, same signals, every value the same double (NaN included)."""
    assert a.time.tobytes() == b.time.tobytes()
    assert a.signals.keys() == b.signals.keys()
    for fmu, signals in a.signals.items():
        assert signals.keys() == b.signals[fmu].keys(), fmu
        for name, values in signals.items():
            other = b.signals[fmu][name]
            assert values.tobytes() == other.tobytes(), f"{fmu}.{name}: {np.flatnonzero(values != other)[:5]}"
    assert (a.failure, a.notes, a.coupling, a.step_size) == (b.failure, b.notes, b.coupling, b.step_size)


def both(make: callable) -> tuple[Result, Result]:
    """make(kernel) run with the Python loop and with the native kernel."""
    python, native = make("python"), make("native")
    assert (python.kernel, native.kernel) == ("python", "native")
    return python, native


def probes(probe_fmu: Path, **plant_parameters) -> dict:
    return {
        "fmus": {
            "controller": {"path": str(probe_fmu)},
            "plant": {"path": str(probe_fmu), "parameters": plant_parameters},
        },
        "connections": {"plant.clock": "controller.u", "controller.y": "plant.u"},
        "coupling": {"order": ["controller", "plant"]},
    }


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("decimation", [1, 3, 7])
def test_probe_pair_is_bit_identical_across_chunks_and_decimations(probe_fmu, coupling, decimation):
    """4345 steps cross two chunk boundaries; 3 and 7 do not divide them (the stop-time row)."""
    steps = 2 * CHUNK + 345
    cmap = map_from_dict(probes(probe_fmu))

    def run(kernel: str) -> Result:
        m = Master(cmap, coupling=coupling, step_size=1e-3, decimation=decimation, progress=False, kernel=kernel)
        return m.run(steps * 1e-3)

    python, native = both(run)
    assert_identical(python, native)
    assert native.time[-1] == steps * 1e-3
    # and they are the probes' known answer (test_master.py): plant.y at t_k is the clock sampled
    # at t_(k-delay), which the probe computes as t + h
    delay = 2 if coupling == "jacobi" else 1
    j = np.rint(native.time / 1e-3).astype(int) - delay
    np.testing.assert_allclose(native["plant.y"][1:], np.where(j >= 1, j * 1e-3, 0.0)[1:], rtol=0, atol=1e-12)


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
def test_an_input_that_changes_at_every_step_is_bit_identical(probe_fmu, coupling):
    data = probes(probe_fmu)
    del data["connections"]["plant.clock"]
    u = np.sin(np.arange(3000) * 0.01)

    def run(kernel: str) -> Result:
        inputs = [InputSignal("controller", "u", u)]
        return Master(map_from_dict(data), coupling=coupling, step_size=1e-3, inputs=inputs, kernel=kernel).run(3.0)

    python, native = both(run)
    assert_identical(python, native)
    np.testing.assert_array_equal(native["controller.y"][1:], u)


def conversion_map(kind: str, angle_probe_fmu: Path, plant_fmu: Path) -> dict:
    """offset: two AngleProbes, one's temperature in K into the other's degC input (a factor and
    an offset), plus their angles as they are; factor: the plant's rotor angle in rad into an
    AngleProbe's deg input (a pure factor), the plant turning at 40 rad/s."""
    if kind == "offset":
        return {
            "fmus": {
                "a": {"path": str(angle_probe_fmu), "inputs": {"temperature": 21.7}},
                "b": {"path": str(angle_probe_fmu)},
            },
            "connections": {
                "a.angle_received": "b.rotor_angle",
                "b.angle_received": "a.rotor_angle",
                "a.temperature_kelvin": "b.temperature",
            },
        }
    return {
        "fmus": {
            "plant": {
                "path": str(plant_fmu),
                "parameters": {"omega_0": 40.0},
                "inputs": {"duty[1]": 0.0, "duty[2]": 0.0, "duty[3]": 0.0, "T_load": 0.0, "omega_set": 0.0},
            },
            "b": {"path": str(angle_probe_fmu), "inputs": {"temperature": 20.0}},
        },
        "connections": {"plant.theta": "b.rotor_angle"},
    }


@pytest.mark.parametrize("kind", ["offset", "factor"])
@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
def test_unit_conversions_are_bit_identical(angle_probe_fmu, plant_fmu, kind, coupling):
    """The kernel's product-then-sum is numpy's factor * x + offset, bit for bit, and numpy's
    product alone where every offset is 0."""
    data = conversion_map(kind, angle_probe_fmu, plant_fmu)

    def run(kernel: str) -> Result:
        return Master(map_from_dict(data), coupling=coupling, step_size=1e-4, progress=False, kernel=kernel).run(0.25)

    python, native = both(run)
    assert_identical(python, native)
    master = Master(map_from_dict(data), coupling=coupling)
    offsets = {any(m.conversion.offset) for m in master.structure.members if m.conversion is not None}
    assert offsets == {kind == "offset"}  # the kind of conversion the case is about ran
    if kind == "offset":
        np.testing.assert_allclose(native["b.temperature_received"][2:], 21.7, rtol=0, atol=1e-12)
    else:
        # b reports at t_k+1 the angle it held: the plant's of t_k (Jacobi) or of t_k+1 (Gauss-Seidel)
        theta = native["plant.theta"]
        held = theta[:-1] if coupling == "jacobi" else theta[1:]
        assert np.ptp(held) > 1.0
        np.testing.assert_allclose(native["b.angle_received"][1:], np.degrees(held), rtol=1e-14, atol=1e-12)


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("speed", ["400", "0:300,0.02:500", "csv"], ids=["constant", "steps", "csv-profile"])
def test_the_drive_is_bit_identical_for_every_kind_of_scenario(plant_fmu, controller_fmu, tmp_path, coupling, speed):
    """Our plant and controller (Real and Integer outputs, a scenario whose speed reference is a
    constant, steps or a CSV ramp, and a load step)."""
    if speed == "csv":
        profile = tmp_path / "speed.csv"
        profile.write_text("time,speed\n0,250\n0.03,450\n0.05,450\n")
        speed = str(profile)
    scenario = Scenario(speed=Profile.parse(speed, "speed"), load=Profile.parse("0:5,0.025:3", "load"), stop_time=0.05)

    def run(kernel: str) -> Result:
        return run_drive(
            scenario, plant=plant_fmu, controller=controller_fmu, coupling=coupling, progress=False, kernel=kernel
        ).result

    python, native = both(run)
    assert_identical(python, native)
    assert "strategy" in native.signals["controller"]  # an Integer output went through the kernel
    assert np.ptp(native["plant.omega"]) > 0  # the drive moved


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("decimation", [1, 4])
def test_a_failure_mid_run_keeps_the_same_points_and_says_the_same(probe_fmu, coupling, decimation):
    """The plant fails at the step from 0.3 s (step 3000, in the second chunk)."""
    cmap = map_from_dict(probes(probe_fmu, fail_at=0.29995))

    def run(kernel: str) -> tuple[str, Result]:
        m = Master(cmap, coupling=coupling, step_size=1e-4, decimation=decimation, progress=False, kernel=kernel)
        with pytest.raises(SimulationError) as err:
            m.run(0.5)
        return str(err.value), err.value.result

    (python_text, python), (native_text, native) = run("python"), run("native")
    assert native_text == python_text
    assert "plant: fmi2DoStep returned fmi2Error at t = 0.3 s" in native_text
    assert "failing on purpose" in native_text
    assert_identical(python, native)
    assert len(native.time) == 3000 // decimation + 1


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
def test_both_kernels_give_what_a_plain_c_loop_gives(plant_fmu, controller_fmu, tmp_path, coupling):
    """benchmarks/c/drive_loop.c, the FMI calls alone with no master around them (the bench's
    floor), on the default drive: every recorded value of both kernels is the loop's, bit for bit."""
    from benchmarks.kernel import compile_loop, default_master, plan, run_loop

    master = default_master(Scenario(stop_time=0.03), coupling=coupling)
    out = run_loop(compile_loop(tmp_path / "drive_loop"), plan(master, 0.03), tmp_path, rows=True).stdout
    rows = np.array([[float.fromhex(v) for v in line.split()] for line in out.splitlines()[len(master.order) + 1 :]])
    assert rows.shape == (301, master.structure.width)
    for kernel in ("python", "native"):
        master.kernel = kernel
        result = master.run(0.03)
        assert result.kernel == kernel
        for member in master.structure.members:
            for name, column in member.recorded:
                assert result.signals[member.name][name].tobytes() == rows[:, column].tobytes(), (kernel, name)


def test_without_the_kernel_the_master_steps_in_python_and_says_so(probe_fmu, tmp_path, monkeypatch):
    cmap = map_from_dict(probes(probe_fmu))
    reference = Master(cmap, step_size=1e-3, kernel="native").run(0.2)
    not_a_library = tmp_path / "libsrm_kernel.so"
    not_a_library.write_text("not a shared library\n")
    for missing in (tmp_path / "nowhere.so", not_a_library):
        monkeypatch.setenv("SRM_COSIM_KERNEL", str(missing))
        result = Master(cmap, step_size=1e-3).run(0.2)
        assert result.kernel == "python"
        assert any(
            n.startswith("stepped by the Python loop: the native kernel is not available") and str(missing) in n
            for n in result.notes
        ), result.notes
        assert result.time.tobytes() == reference.time.tobytes()
        assert result["plant.clock"].tobytes() == reference["plant.clock"].tobytes()
        with pytest.raises(KernelUnavailable, match="kernel native: .*" + missing.name):
            Master(cmap, step_size=1e-3, kernel="native")
    with pytest.raises(ValueError, match="kernel: expected one of native, python, got 'c'"):
        Master(cmap, kernel="c")


def test_the_cli_refuses_kernel_native_where_it_does_not_load(probe_fmu, tmp_path, monkeypatch, capsys):
    from srm_cosim.cli import main

    monkeypatch.setenv("SRM_COSIM_KERNEL", str(tmp_path / "nowhere.so"))
    code = main(["run", "--kernel", "native", "--stop-time", "0.01", "--output", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "kernel native: no native kernel at" in err


# ---------------------------------------------------------------------------------- reset, sessions


def test_reset_returns_an_instance_to_its_start_values(plant_fmu):
    """fmi2Reset after a run: the parameters and outputs are those of a fresh instance again, and
    the shipped machine data is still there (initialization succeeds without reloading it)."""
    with Fmu(plant_fmu, "fresh") as fresh, Fmu(plant_fmu, "reused") as reused:
        names = [v.name for v in fresh.model_description.modelVariables if v.type == "Real"]
        before = fresh.get_reals(names)
        reused.initialize({"U_dc": 250.0, "omega_0": 30.0}, 0.0, 1.0)
        for _ in range(50):
            reused.set_reals(["duty[1]"], [0.7])
            reused.do_step(1e-4)
        assert reused.get_reals(names) != before
        reused.reset()
        assert reused.get_reals(names) == before
        assert reused.get("machine_data") == fresh.get("machine_data")
        fresh.initialize({}, 0.0, 1.0)
        reused.initialize({}, 0.0, 1.0)
        for _ in range(20):
            fresh.do_step(1e-4)
            reused.do_step(1e-4)
        assert reused.get_reals(names) == fresh.get_reals(names)


@pytest.mark.parametrize("kernel", ["python", "native"])
def test_a_session_reuses_instances_and_gives_what_fresh_ones_give(plant_fmu, controller_fmu, kernel):
    """A sweep over three operating points and back on reused (reset) instances, each run equal
    bit for bit to the same run on fresh instances; a failed run in between changes nothing."""
    scenarios = [Scenario(speed=Profile.constant(rpm), stop_time=0.03) for rpm in (400.0, 250.0, 400.0)]
    fresh = [
        run_drive(s, plant=plant_fmu, controller=controller_fmu, kernel=kernel, progress=False).result
        for s in scenarios
    ]
    with Session() as session:
        reused = []
        for k, s in enumerate(scenarios):
            reused.append(
                run_drive(
                    s, plant=plant_fmu, controller=controller_fmu, kernel=kernel, progress=False, session=session
                ).result
            )
            if k == 0:  # a run that fails at initialization (a bad parameter) leaves nothing behind
                with pytest.raises(Exception, match="U_dc"):
                    run_drive(
                        s,
                        plant=plant_fmu,
                        controller=controller_fmu,
                        kernel=kernel,
                        progress=False,
                        session=session,
                        overrides={"plant": {"U_dc": -1.0}},
                    )
        # two FMUs reset for each good run after the first, and the one the failed run got to
        # (the plant, first in the default map, refused U_dc)
        assert session.reused == 2 * 2 + 1
    for a, b in zip(fresh, reused):
        assert_identical(a, b)
    assert fresh[0]["plant.omega"].tobytes() != fresh[1]["plant.omega"].tobytes()


def test_a_session_run_after_a_failure_reports_only_its_own_failure(probe_fmu):
    cmap = map_from_dict(probes(probe_fmu, fail_at=0.0105))
    with Session() as session:
        texts = []
        for _ in range(2):
            with pytest.raises(SimulationError) as err:
                Master(cmap, step_size=1e-3, progress=False).run(0.05, session=session)
            texts.append(str(err.value))
            assert len(err.value.result.time) == 12
    assert texts[0] == texts[1] and texts[0].count("failing on purpose") == 1


def test_ctrl_c_stops_a_native_run_between_chunks(tmp_path):
    """SIGINT while the kernel steps: taken when the running chunk returns (at most CHUNK steps,
    milliseconds), the FMUs freed, `srm-cosim run` says so and exits 130. The signal is sent
    once the progress bar has appeared, long before the 60 s run could end."""
    import signal
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "srm_cosim.cli", "run", "--kernel", "native", "--stop-time", "60", "--no-plot"]
        + ["--output", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stderr is not None
    proc.stderr.read(1)  # the bar's first output: the run is stepping
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()
    assert "srm-cosim: interrupted" in err.decode()


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
def test_a_swapped_in_controller_is_bit_identical_and_equals_the_plain_loop(
    plant_fmu, hysteresis_fmu, tmp_path, coupling
):
    """The HysteresisController test FMU on our plant through a TOML map (tests/maps/hysteresis.toml):
    both kernels alike, and in Jacobi both equal to plant_demo's plain Python loop of the same law
    (test_master.py's check of the Python loop, now of the kernel too)."""
    from plant_demo import run as python_loop

    from srm_cosim.cosim.connections import load_map
    from test_master import user_map

    cmap = load_map(user_map(tmp_path, plant_fmu, hysteresis_fmu))
    python, native = both(lambda kernel: Master(cmap, coupling=coupling, progress=False, kernel=kernel).run(0.1))
    assert_identical(python, native)
    if coupling == "jacobi":
        reference = python_loop(plant_fmu, 400.0, 6.0, 0.1)
        for name in ("i[1]", "i[2]", "T_e_mean", "theta"):
            np.testing.assert_array_equal(native[f"plant.{name}"][1:], reference[name])
