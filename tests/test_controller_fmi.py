"""DPTCController in libcosim (fmpy's validator, fmutool and `fmpy compile` are in
test_fmi_compliance.py for both FMUs), and its robustness: non-finite inputs, invalid parameters, a wrong step size, two
independent instances, FMU state restore bit for bit, and a truthful ModelStructure."""

from __future__ import annotations

import math

import pytest

from importers import run_in_libcosim
from srm_cosim.fmi.fmu import Fmu, FmuCallError

MODEL = "DPTCController"
COMMUTATION_INPUTS = {
    "i[1]": 5.0,
    "i[2]": 2.0,
    "i[3]": 0.0,
    "theta": math.radians(18.0),
    "omega": 41.9,
    "T_ref_in": 5.0,
}
OUTPUTS = ["duty[1]", "duty[2]", "duty[3]", "T_ref", "T_ref_phase[1]", "T_ref_phase[2]", "T_est", "omega_lim"]


def test_libcosim_loads_and_steps_with_no_error_logged(controller_fmu):
    args = [f"{k}={v}" for k, v in COMMUTATION_INPUTS.items()] + ["control_mode=1"]
    values = run_in_libcosim(controller_fmu, 0.01, 1e-4, args)["values"]
    # it really controlled: T_ref taken from T_ref_in, a commutation with flux on phase 1
    assert values["T_ref"] == 5.0 and values["T_est"] > 1.0
    assert -1.0 <= values["duty[2]"] <= 1.0 and values["omega_lim"] < 1e4


def test_model_description_declares_a_fixed_step_sampled_controller(controller_fmu):
    from fmpy import read_model_description

    md = read_model_description(str(controller_fmu))
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert md.defaultExperiment.stepSize == "1e-4"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert {v.name for v in outputs} >= {
        "duty[1]",
        "duty[2]",
        "duty[3]",
        "T_ref",
        "T_ref_phase[1]",
        "T_ref_phase[2]",
        "T_ref_phase[3]",
        "T_est",
        "strategy",
        "omega_lim",
    }
    assert all(u.dependencies == [] for u in md.outputs)  # sampled: no direct feedthrough
    names = {v.name: v for v in md.modelVariables}
    assert names["method"].type == "Integer" and names["method"].start == "4"
    assert names["theta_on"].unit == "rad" and names["theta_on"].displayUnit == "deg"


@pytest.mark.physics
def test_outputs_do_not_depend_on_inputs_at_the_same_communication_point(controller_fmu, open_fmu):
    fmu = open_fmu(controller_fmu, {"control_mode": 1})
    fmu.set(COMMUTATION_INPUTS)
    fmu.do_step(1e-4)
    names = ["duty[1]", "duty[2]", "duty[3]", "T_ref", "T_est", "omega_lim"]
    before = fmu.get_reals(names)
    fmu.set({"i[1]": 9.0, "theta": 1.0, "T_ref_in": 1.0})
    assert fmu.get_reals(names) == before
    fmu.do_step(1e-4)
    assert fmu.get_reals(names) != before


@pytest.mark.physics
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["i[2]", "theta", "omega", "omega_ref", "T_ref_in"])
def test_a_non_finite_input_is_an_error_naming_the_variable(controller_fmu, open_fmu, name, bad):
    fmu = open_fmu(controller_fmu)
    with pytest.raises(FmuCallError) as error:
        fmu.set_reals([name], [bad])  # straight to fmi2SetReal: Fmu.set refuses it before the FMU sees it
    assert error.value.function == "fmi2SetReal"
    assert any(f"'{name}'" in m and "finite" in m for m in error.value.messages), error.value.messages


@pytest.mark.physics
@pytest.mark.parametrize(
    "parameters, named",
    [
        ({"method": 0}, "method"),
        ({"method": 5}, "method"),
        ({"n_alloc": 0}, "n_alloc"),
        ({"alloc_set": 2}, "alloc_set"),
        ({"alloc_set": -1}, "alloc_set"),
        ({"speed_limit": 3}, "speed_limit"),
        ({"n_alloc": 2**31 - 1}, "n_alloc"),  # bounded: INT_MAX made the costing loop overflow and never end
        ({"theta_on": 0.2, "theta_off": 0.2}, "theta_off"),
        ({"theta_on": 0.3, "theta_off": 0.1}, "theta_off"),
        ({"Ts": 0.0}, "Ts"),
        ({"Ts": -1e-4}, "Ts"),
        ({"i_max": 0.0}, "i_max"),
        ({"i_max": -1.0}, "i_max"),
        ({"control_mode": 2}, "control_mode"),
        ({"speed_hysteresis": 1.5}, "speed_hysteresis"),
        ({"T_ref_0": 20.0}, "T_ref_0"),
        ({"U_dc": 0.0}, "U_dc"),
        ({"duty_0[2]": 0.5, "method": 1}, "duty_0[2]"),
    ],
)
def test_invalid_parameters_are_rejected_at_initialization(controller_fmu, open_fmu, parameters, named):
    with pytest.raises(FmuCallError) as error:
        open_fmu(controller_fmu, parameters)
    text = "\n".join(error.value.messages)
    assert error.value.function == "fmi2ExitInitializationMode" and "fmi2ExitInitializationMode" in str(error.value)
    assert f"parameter '{named}'" in text, text


@pytest.mark.physics
def test_a_step_other_than_Ts_is_rejected_with_a_clear_message(controller_fmu, open_fmu):
    fmu = open_fmu(controller_fmu, {"control_mode": 1})
    fmu.do_step(1e-4)
    fmu.do_step(1e-4 * (1 + 1e-9))  # rounding of a t0 + k*h clock is accepted
    with pytest.raises(FmuCallError) as error:
        fmu.do_step(2e-4)
    text = "\n".join(error.value.messages)
    assert "differs from the control period Ts" in text and "needs h = Ts" in text, text


def drive(fmu: Fmu, steps: int, seed: float) -> list[list[float]]:
    """A deterministic input sequence through a commutation; returns every output after each step."""
    return [row for k in range(steps) for row in drive_one(fmu, k, seed)]


@pytest.mark.physics
def test_two_instances_are_independent(controller_fmu, open_fmu):
    with (
        open_fmu(controller_fmu, {"method": 4}, instance_name="a") as alone_a,
        open_fmu(controller_fmu, {"method": 3, "control_mode": 1}, instance_name="b") as alone_b,
    ):
        ref_a, ref_b = drive(alone_a, 40, 0.0), drive(alone_b, 40, 1.0)
    a = open_fmu(controller_fmu, {"method": 4}, instance_name="a2")
    b = open_fmu(controller_fmu, {"method": 3, "control_mode": 1}, instance_name="b2")
    rows_a, rows_b = [], []
    for _ in range(40):  # interleaved, one step each
        rows_a += drive_one(a, len(rows_a), 0.0)
        rows_b += drive_one(b, len(rows_b), 1.0)
    assert rows_a == ref_a and rows_b == ref_b


def drive_one(fmu: Fmu, k: int, seed: float) -> list[list[float]]:
    theta = math.radians(15.0 + 0.3 * k + seed)
    fmu.set(
        {
            "i[1]": 5.0 * math.exp(-0.02 * k),
            "i[2]": 0.1 * k,
            "i[3]": 0.0,
            "theta": theta,
            "omega": 41.9 + seed,
            "omega_ref": 45.0,
            "T_ref_in": 5.0,
        }
    )
    fmu.do_step(1e-4)
    return [fmu.get_reals(OUTPUTS) + [fmu.get("strategy"), fmu.get("alloc_index")]]


@pytest.mark.physics
@pytest.mark.parametrize("method", [1, 2, 3, 4])
def test_fmu_state_restore_reproduces_outputs_bit_for_bit(controller_fmu, open_fmu, method):
    fmu = open_fmu(controller_fmu, {"method": method})  # speed mode: the PI integrator is state too
    drive(fmu, 10, 0.0)
    state = fmu.get_state()
    blob = fmu.serialize_state(state)
    grid = fmu.grid
    first = [drive_one(fmu, 10 + k, 0.0)[0] for k in range(30)]
    fmu.set_state(state)
    fmu.grid = grid
    second = [drive_one(fmu, 10 + k, 0.0)[0] for k in range(30)]
    restored = fmu.deserialize_state(blob)
    fmu.set_state(restored)
    fmu.grid = grid
    third = [drive_one(fmu, 10 + k, 0.0)[0] for k in range(30)]
    fmu.free_state(state)
    fmu.free_state(restored)
    assert first == second == third
    assert len({tuple(r) for r in first}) > 10  # the outputs did change along the way
