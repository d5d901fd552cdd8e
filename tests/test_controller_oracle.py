"""DPTCController against the independent oracle (tests/controller_oracle.py): for random valid
controller states (currents, angle, speed, T_ref, previous duties, PI integrator, DPTC fallback
state reached through a preceding period) the FMU's duties and per-phase allocations agree with
the plain-Python implementation of torque-control.md: within 1e-9 for the continuous methods
(PWM-DITC, DPTC), exactly for the switching-state methods (DITC, FCS-MPTC)."""

from __future__ import annotations

import math
import random
from collections import Counter

import pytest

from controller_oracle import DITC, DPTC, FCS_MPTC, PWM_DITC, FmuController, Inputs, Memory, Oracle, Params
from srm_cosim.machine.geometry import Geometry

TRIALS = 1000  # per method; each trial is two control periods
TOLERANCE = 4e-11  # FMU vs oracle, rounding: measured up to 3.9e-12 (DPTC duty, seeded trials); bound 4e-11
NAMES = {DITC: "DITC", FCS_MPTC: "FCS-MPTC", PWM_DITC: "PWM-DITC", DPTC: "DPTC"}


def random_inputs(rng: random.Random, speed_mode: bool, geometry: Geometry) -> Inputs:
    """A sample a drive can produce: currents 0..12 A (a quarter exactly 0, i.e. no flux), any
    angle (two revolutions: the geometry does not matter), speed 0..1150 rpm (beyond DPTC's speed
    limit), T_ref within and beyond 0..T_max."""
    currents = tuple(0.0 if rng.random() < 0.25 else rng.uniform(0.0, 12.0) for _ in range(3))
    theta = rng.uniform(0.0, 4.0 * math.pi)
    omega = rng.uniform(0.0, 120.0)
    T_ref_in = rng.uniform(0.0, 12.0) if rng.random() < 0.9 else rng.choice([-2.0, 15.0])
    omega_ref = omega + rng.uniform(-30.0, 30.0) if speed_mode else 0.0
    return Inputs(currents, theta, omega, omega_ref, T_ref_in)


def commutation_inputs(rng: random.Random, speed_mode: bool, geometry: Geometry) -> Inputs:
    """A sample taken during a commutation below the speed limit: outgoing phase 17-22 deg with
    2-9 A, incoming phase one stroke (15 deg) behind it with 0-8 A, third phase mostly empty,
    0..500 rpm; in any of the electrical periods of a revolution."""
    stroke, period = geometry.stroke, geometry.electrical_period
    q = rng.randrange(3)
    theta = math.radians(rng.uniform(17.0, 22.0)) + q * stroke + rng.randrange(geometry.rotor_poles) * period
    currents = [0.0, 0.0, 0.0]
    currents[q] = rng.uniform(2.0, 9.0)
    currents[(q + 1) % 3] = rng.uniform(0.0, 8.0)
    currents[(q + 2) % 3] = 0.0 if rng.random() < 0.8 else rng.uniform(0.0, 1.0)
    omega = rng.uniform(0.0, 52.0)
    omega_ref = omega + rng.uniform(-30.0, 30.0) if speed_mode else 0.0
    return Inputs(tuple(currents), theta, omega, omega_ref, rng.uniform(0.0, 12.0))


def random_duty(rng: random.Random, discrete: bool) -> tuple:
    if discrete:
        return tuple(rng.choice([-1.0, 0.0, 1.0]) for _ in range(3))
    return tuple(rng.choice([-1.0, 0.0, 1.0]) if rng.random() < 0.2 else rng.uniform(-1.0, 1.0) for _ in range(3))


def random_params(rng: random.Random, method: int) -> Params:
    speed_mode = rng.random() < 0.25
    return Params(
        method=method,
        control_mode=0 if speed_mode else 1,
        delay_compensation=rng.random() < 0.7,
        n_alloc=rng.choice([1, 2, 10, 10, 10, 40]),
        i_max=rng.choice([10.0, 10.0, 7.0]),
        lambda_sw=rng.choice([0.0, 0.0, 0.5]),
        T_ref_0=rng.uniform(0.0, 12.0) if speed_mode else 0.0,
    )


def compare(method: int, fmu_out: dict, oracle_out) -> dict:
    """Deviations of one period; duties and allocations must agree, strategy and index exactly."""
    duty_dev = max(abs(fmu_out[f"duty[{k + 1}]"] - oracle_out.duty[k]) for k in range(3))
    alloc_dev = max(abs(fmu_out[f"T_ref_phase[{k + 1}]"] - oracle_out.T_phase_ref[k]) for k in range(3))
    return {
        "duty": duty_dev,
        "alloc": alloc_dev,
        "T_ref": abs(fmu_out["T_ref"] - oracle_out.T_ref),
        "T_est": abs(fmu_out["T_est"] - oracle_out.T_est),
        "omega_lim": abs(fmu_out["omega_lim"] - oracle_out.omega_lim) / max(1.0, oracle_out.omega_lim),
        "strategy": fmu_out["strategy"] != oracle_out.strategy,
        "alloc_index": fmu_out["alloc_index"] != oracle_out.alloc_index,
    }


@pytest.mark.physics
@pytest.mark.parametrize(
    "method", [DITC, pytest.param(FCS_MPTC, marks=pytest.mark.slow), PWM_DITC, DPTC], ids=NAMES.get
)
def test_fmu_agrees_with_the_oracle_on_random_states(method, controller_fmu, controller_tables, controller_geometry):
    rng = random.Random(20230000 + method)
    discrete = method in (DITC, FCS_MPTC)
    worst = Counter()
    coverage = Counter()
    periods = 0
    with FmuController(controller_fmu) as fmu:
        for trial in range(TRIALS):
            params = random_params(rng, method)
            oracle = Oracle(controller_tables, params)
            duty_0 = random_duty(rng, discrete)
            fmu.start(params, duty_0)
            memory = Memory(integrator=params.T_ref_0, duty_prev=duty_0)
            for _ in range(2):  # the second period starts from the memory the first one left
                sampler = commutation_inputs if rng.random() < 0.5 else random_inputs
                u = sampler(rng, params.control_mode == 0, controller_geometry)
                got = fmu.period(u)
                expected = oracle.step(u, memory)
                memory = expected.memory
                dev = compare(method, got, expected)
                periods += 1
                for key, value in dev.items():
                    worst[key] = max(worst[key], float(value))
                coverage[
                    (
                        expected.strategy,
                        expected.alloc_index
                        if expected.alloc_index < 1
                        else ("end" if expected.alloc_index == params.n_alloc else "inner"),
                    )
                ] += 1
                if discrete:
                    coverage["duty", tuple(expected.duty)] += 1
                if discrete:
                    assert [got[f"duty[{k + 1}]"] for k in range(3)] == expected.duty, (trial, u, got, expected)
                assert dev["duty"] <= TOLERANCE and dev["alloc"] <= TOLERANCE, (trial, params, u, got, expected)
                assert not dev["strategy"] and not dev["alloc_index"], (trial, params, u, got, expected)
                assert dev["T_ref"] <= 1e-12 and dev["T_est"] <= TOLERANCE and dev["omega_lim"] <= 1e-12
    print(
        f"\n{NAMES[method]}: {periods} periods from {TRIALS} random states; max |duty| deviation "
        f"{worst['duty']:.2e}, max |T_ref_phase| deviation {worst['alloc']:.2e} N.m, "
        f"T_est {worst['T_est']:.2e} N.m; strategy/index mismatches: 0"
    )
    assert periods >= 2 * TRIALS
    # The random states must reach every branch of the method, or agreement proves little.
    if method == DPTC:
        # the cost is mostly monotone along the set, so interior minima are the rarest case
        needed = {(DPTC, -1): 20, (DPTC, 0): 20, (DPTC, "end"): 20, (DPTC, "inner"): 3, (PWM_DITC, -1): 20}
        for key, count in needed.items():
            assert coverage[key] >= count, (key, coverage)
    if discrete:
        patterns = {key[1] for key in coverage if isinstance(key, tuple) and key[0] == "duty"}
        assert len(patterns) >= (4 if method == DITC else 9), patterns
