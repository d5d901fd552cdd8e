"""AveragedPlantME (tests/fmus/averaged_plant_me), the plant of tests/foreign/srm_plant.py as an FMI
2.0 Model Exchange FMU for the master's Model Exchange tests: a valid ME description, the same
trajectories as the Co-Simulation plant (within Heun's error, estimated by Richardson), an energy
balance closed by an independent integrator, and NaN inputs refused naming the variable.

The FMU is build/test_fmus/AveragedPlantME.fmu (`make test` builds it); SRM_COSIM_TEST_FMU_DIR,
when set, names another folder holding it (a build outside the checkout's build/)."""

from __future__ import annotations

import ctypes
import importlib.util
import os
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.validation import validate_fmu
from scipy.integrate import quad, solve_ivp

from srm_cosim import locations
from srm_cosim.fmi.fmu import unpacked

ROOT = Path(__file__).resolve().parents[1]
STOP = 0.01  # s: a third of an electrical period at 40 rad/s
SWITCH = 0.004  # s: phase 1 goes from magnetising (0.5) to demagnetising (-1): its flux reaches the clamp
PARAMETERS = {"theta_0": 0.1, "omega_0": 40.0}
BEFORE = {"duty[1]": 0.5, "duty[2]": 0.3, "duty[3]": 0.0, "T_load": 0.5, "omega_set": 41.9}
AFTER = {**BEFORE, "duty[1]": -1.0}
MECHANICS = {"free": {}, "held": {"speed_mode": 1}}
OUTPUTS = ("i[1]", "i[2]", "i[3]", "T_e", "theta", "omega")
STATES = ("psi[1]", "psi[2]", "psi[3]", "theta", "omega")
# the Co-Simulation plant's communication step: its Heun substeps are a tenth of it (SUBSTEPS)
CS_STEP = 1e-5
RECORD = 1e-4  # s between the compared points


@pytest.fixture(scope="session")
def me_fmu() -> Path:
    folder = os.environ.get("SRM_COSIM_TEST_FMU_DIR")
    path = Path(folder) / "AveragedPlantME.fmu" if folder else locations.test_fmu_path("AveragedPlantME")
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `make test` (or build_fmu.py AveragedPlantME) first")
    return path


@pytest.fixture(scope="session")
def cs_plant(tmp_path_factory) -> Path:
    """The pythonfmu Co-Simulation plant, built as tests/test_foreign_plant.py builds it."""
    pytest.importorskip("pythonfmu", reason="pythonfmu (PyPI, the test extra) builds the Co-Simulation plant")
    from test_foreign_plant import _build

    return _build(tmp_path_factory.mktemp("cs_plant"), {})


@pytest.fixture(scope="session")
def analytic() -> ModuleType:
    """tests/foreign/srm_plant.py as a module: the analytic magnetisation psi(x, i) in Python."""
    pytest.importorskip("pythonfmu", reason="tests/foreign/srm_plant.py imports pythonfmu")
    spec = importlib.util.spec_from_file_location("srm_plant", ROOT / "tests" / "foreign" / "srm_plant.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def input_signal() -> np.ndarray:
    """BEFORE until SWITCH, AFTER from it on: fmpy's Model Exchange loop makes the repeated time an
    input event and applies AFTER in event mode."""
    names = list(BEFORE)
    rows = [(0.0, BEFORE), (SWITCH, BEFORE), (SWITCH, AFTER), (STOP, AFTER)]
    return np.array(
        [(t, *(d[n] for n in names)) for t, d in rows], dtype=[("time", float)] + [(n, float) for n in names]
    )


def run_me(fmu: Path, solver: str, start_values: dict[str, float], step: float | None = None) -> np.ndarray:
    """OUTPUTS at RECORD, RECORD*2, ..., STOP: CVode at rtol 1e-12, or fmpy's forward Euler, which
    takes one step per output interval (so the interval is the step, and every n-th row is kept)."""
    interval = RECORD if step is None else step
    result = simulate_fmu(
        str(fmu),
        solver=solver,
        relative_tolerance=1e-12,
        stop_time=STOP,
        output_interval=interval,
        step_size=step,
        start_values=start_values,
        input=input_signal(),
        output=list(OUTPUTS),
        record_events=False,
    )
    every = round(RECORD / interval)
    assert np.allclose(result["time"][every::every], np.arange(1, round(STOP / RECORD) + 1) * RECORD)
    return np.stack([result[name][every::every] for name in OUTPUTS], axis=1)


def run_cs(fmu: Path, start_values: dict[str, float], step: float) -> np.ndarray:
    """OUTPUTS of the Co-Simulation plant at the same points, BEFORE's inputs switched to AFTER's at
    the step that starts at SWITCH (fmpy's CS loop would apply them one step late)."""
    md = read_model_description(str(fmu))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unpacked(fmu),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="cs",
    )
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        reals = {k: v for k, v in start_values.items() if k != "speed_mode"}
        slave.setReal([refs[k] for k in reals], list(reals.values()))
        if "speed_mode" in start_values:
            slave.setInteger([refs["speed_mode"]], [int(start_values["speed_mode"])])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        every, switch = round(RECORD / step), round(SWITCH / step)
        rows = []
        for k in range(round(STOP / step)):
            inputs = BEFORE if k < switch else AFTER
            slave.setReal([refs[n] for n in inputs], list(inputs.values()))
            slave.doStep(k * step, step)
            if (k + 1) % every == 0:
                rows.append(slave.getReal([refs[n] for n in OUTPUTS]))
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.array(rows)


def test_the_model_description_is_model_exchange_2_0_with_five_states(me_fmu):
    assert validate_fmu(str(me_fmu)) == []
    md = read_model_description(str(me_fmu), validate=True)
    assert md.fmiVersion == "2.0" and md.coSimulation is None
    assert md.modelExchange is not None and md.modelExchange.modelIdentifier == "AveragedPlantME"
    assert md.numberOfEventIndicators == 0
    assert [d.variable.derivative.name for d in md.derivatives] == list(STATES)
    assert [d.variable.name for d in md.derivatives] == [f"der({s})" for s in STATES]
    assert [o.variable.name for o in md.outputs] == ["i[1]", "i[2]", "i[3]", "theta", "omega", "T_e"]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == ["duty[1]", "duty[2]", "duty[3]", "T_load", "omega_set"]
    starts = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    assert starts == {
        "U_dc": "300",
        "R": "0.9",
        "J": "0.01",
        "B": "0.005",
        "theta_0": "0",
        "omega_0": "0",
        "speed_mode": "0",
    }


@pytest.mark.parametrize("mechanics", MECHANICS)
def test_cvode_agrees_with_the_cs_plant_within_heuns_error(me_fmu, cs_plant, mechanics):
    """Heun's global error is C h^2 + O(h^3), so the plant at step h and at h/2 differ by
    (3/4) C h^2: the error of the h run is 4/3 of that difference (Richardson). CVode at rtol 1e-12
    is exact on that scale (it moves by < 2e-8 A from rtol 1e-11 to 1e-12, so its own error is a few
    1e-9 A; the bound allows 1e-8): the h run is within twice that estimate of ours, and halving h
    brings it at least twice closer (4 times for a pure h^2 error, less where CVode's error shows)."""
    start = {**PARAMETERS, **MECHANICS[mechanics]}
    ours = run_me(me_fmu, "CVode", {**start, **BEFORE})
    coarse, fine = run_cs(cs_plant, start, CS_STEP), run_cs(cs_plant, start, CS_STEP / 2)
    heun_error = 4 / 3 * np.abs(coarse - fine).max(axis=0)
    error, error_fine = np.abs(ours - coarse).max(axis=0), np.abs(ours - fine).max(axis=0)
    for k, name in enumerate(OUTPUTS):
        assert error[k] <= 2 * heun_error[k] + 1e-8, (name, error[k], heun_error[k])
    currents = slice(0, 2)  # phase 3 carries no current (duty 0, no flux)
    assert error[currents].max() < 1e-6 and np.all(error_fine[currents] < error[currents] / 2)
    assert np.all(ours[:, 2] == 0) and ours[:, 0].max() > 5 and abs(ours[-1, 0]) < 1e-9  # phase 1 demagnetised
    if mechanics == "held":
        assert ours[:, 5] == pytest.approx(BEFORE["omega_set"], rel=1e-15)  # fmpy interpolates the input
        theta = PARAMETERS["theta_0"] + BEFORE["omega_set"] * RECORD * np.arange(1, len(ours) + 1)
        assert ours[:, 4] == pytest.approx(theta, rel=1e-12)
    else:
        assert abs(ours[-1, 5] - PARAMETERS["omega_0"]) > 1  # the torque moved the rotor


def test_euler_converges_to_the_cvode_solution_at_first_order(me_fmu):
    """fmpy's forward Euler runs the FMU through the input event and the clamp; its error against
    CVode is first order in the step."""
    ours = run_me(me_fmu, "CVode", {**PARAMETERS, **BEFORE})
    errors = [
        np.abs(run_me(me_fmu, "Euler", {**PARAMETERS, **BEFORE}, step) - ours).max(axis=0) for step in (2e-6, 1e-6)
    ]
    assert errors[1][:2].max() < 2e-3  # A
    assert 1.6 < errors[0][1] / errors[1][1] < 2.4  # halving the step halves the error


class MeInstance:
    """An instance of the FMU in continuous-time mode, driven through fmpy's FMU2Model; what it
    logged is in `messages`."""

    def __init__(self, fmu: Path, parameters: dict[str, float]) -> None:
        md = read_model_description(str(fmu))
        self.refs = {v.name: v.valueReference for v in md.modelVariables}
        self.messages: list[str] = []
        self._logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, message: self.messages.append(message.decode())
        )
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self.model = FMU2Model(
            guid=md.guid,
            unzipDirectory=unpacked(fmu),
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName="me",
        )
        self.model.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.model.setupExperiment(startTime=0.0)
        self.set(parameters)
        self.model.enterInitializationMode()
        self.model.exitInitializationMode()
        self.model.newDiscreteStates()
        self.model.enterContinuousTimeMode()
        self.x, self.dx = np.zeros(len(STATES)), np.zeros(len(STATES))
        self._px = self.x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._pdx = self.dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def set(self, values: dict[str, float]) -> None:
        self.model.setReal([self.refs[n] for n in values], list(values.values()))

    def get(self, names: tuple[str, ...]) -> list[float]:
        return self.model.getReal([self.refs[n] for n in names])

    def states(self) -> np.ndarray:
        self.model.getContinuousStates(self._px, self.x.size)
        return self.x.copy()

    def derivatives(self, t: float, x: np.ndarray) -> np.ndarray:
        self.x[:] = x
        self.model.setTime(t)
        self.model.setContinuousStates(self._px, self.x.size)
        self.model.getDerivatives(self._pdx, self.dx.size)
        return self.dx.copy()

    def free(self) -> None:
        self.model.freeInstance()


@pytest.fixture
def instance(me_fmu) -> Iterator[MeInstance]:
    made = MeInstance(me_fmu, {**PARAMETERS, "T_load": BEFORE["T_load"]})
    yield made
    made.free()


def test_the_energy_balance_closes(instance, analytic):
    """Integrated by scipy (DOP853, rtol 1e-11) from the FMU's own derivatives, with the powers as
    three more states: what the source delivers is what the copper dissipates, plus the field energy
    at the end (zero at the start), plus the work of the torque. The torque is the co-energy's
    derivative, so the balance holds only if currents, torque and magnetisation are one model."""
    U_dc, R = 300.0, 0.9
    duty_names = ("duty[1]", "duty[2]", "duty[3]")

    def powers(t: float, y: np.ndarray, duty: np.ndarray) -> np.ndarray:
        dx = instance.derivatives(t, y[:5])
        *currents, torque, omega = instance.get(("i[1]", "i[2]", "i[3]", "T_e", "omega"))
        i = np.array(currents)
        return np.concatenate([dx, [U_dc * duty @ i, R * i @ i, torque * omega]])

    y = np.concatenate([instance.states(), np.zeros(3)])
    for start, end, inputs in ((0.0, SWITCH, BEFORE), (SWITCH, STOP, AFTER)):
        instance.model.enterEventMode()
        instance.set({n: inputs[n] for n in duty_names})
        instance.model.newDiscreteStates()
        instance.model.enterContinuousTimeMode()
        duty = np.array([inputs[n] for n in duty_names])
        run = solve_ivp(powers, (start, end), y, method="DOP853", rtol=1e-11, atol=1e-12, args=(duty,))
        assert run.success
        y = run.y[:, -1]
    psi, theta = y[:3], y[3]
    assert abs(psi[0]) < 1e-9 and psi[1] > 0.5 and psi[2] == 0  # phase 1 reached the clamp

    def field_energy(p: int) -> float:
        """W_f = i psi - the co-energy, the integral of psi(i) from 0 to the phase's current."""
        g, _ = analytic._shape((theta - p * analytic.STROKE) % (2 * analytic.S))
        i = analytic._current(g, psi[p], 1.0)
        return i * psi[p] - quad(lambda c: analytic._flux(g, c), 0.0, i, epsabs=1e-14, epsrel=1e-13)[0]

    source, copper, work = y[5:]
    field = sum(field_energy(p) for p in range(3))
    assert source > 10 and min(copper, field, work) > 1  # J: every term counts
    assert source - copper - field - work == pytest.approx(0.0, abs=1e-9 * source)


def test_a_nan_input_is_refused_naming_the_variable(instance):
    with pytest.raises(Exception, match="fmi2SetReal"):
        instance.set({"duty[2]": float("nan")})
    assert any("'duty[2]' must be a finite number, got nan" in m for m in instance.messages), instance.messages


def test_a_nan_state_is_refused_naming_the_state(instance):
    x = instance.states()
    x[0] = float("nan")
    with pytest.raises(Exception, match="fmi2SetContinuousStates"):
        instance.derivatives(0.0, x)
    assert any("state 'psi[1]' must be a finite number, got nan" in m for m in instance.messages), instance.messages
