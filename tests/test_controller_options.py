"""DPTC's options `alloc_set` and `speed_limit` (docs/controller.md "DPTC options") against the
independent oracle (tests/controller_oracle.py), and what their documentation promises:
- every (alloc_set, speed_limit) pair agrees with the oracle on random controller states;
- the symmetric set's j = 0 keeps the moving phase's flux, its candidates all sum to T_ref and lie
  in both phases' reachable ranges whenever T_ref is reachable;
- speed_limit = 0 never falls back, 2 compares the speed with a boundary that depends on T_ref and
  theta_on only (not on the sampled currents), equal to an independent computation from the
  analytic machine model of machine-model.md;
- the defaults are the spec's reading and the per-period limit (the committed reference traces,
  `srm-cosim verify`, are the bit-level check that nothing else changed)."""

from __future__ import annotations

import math
import random
from collections import Counter

import pytest
from scipy.optimize import brentq

from controller_oracle import DPTC, PWM_DITC, FmuController, Inputs, Memory, Oracle, Params
from srm_cosim.fmi.fmu import read_model_description
from test_controller_oracle import commutation_inputs, compare, random_duty, random_inputs, random_params

TRIALS = 300  # per option pair; each trial is two control periods
TOLERANCE = 4e-11  # FMU vs oracle, rounding: measured up to 3.9e-12 (DPTC duty, seeded trials); bound 4e-11


@pytest.mark.physics
@pytest.mark.parametrize("speed_limit", [0, 1, 2], ids=["limit-off", "limit-period", "limit-boundary"])
@pytest.mark.parametrize("alloc_set", [0, 1], ids=["spec", "symmetric"])
def test_options_agree_with_the_oracle(alloc_set, speed_limit, controller_fmu, controller_tables, controller_geometry):
    rng = random.Random(1300 + 10 * alloc_set + speed_limit)
    coverage: Counter = Counter()
    worst = 0.0
    with FmuController(controller_fmu) as fmu:
        for trial in range(TRIALS):
            params = Params(**{**random_params(rng, DPTC).__dict__, "alloc_set": alloc_set, "speed_limit": speed_limit})
            oracle = Oracle(controller_tables, params)
            duty_0 = random_duty(rng, False)
            fmu.start(params, duty_0)
            memory = Memory(integrator=params.T_ref_0, duty_prev=duty_0)
            for _ in range(2):
                sampler = commutation_inputs if rng.random() < 0.5 else random_inputs
                u = sampler(rng, params.control_mode == 0, controller_geometry)
                got = fmu.period(u)
                expected = oracle.step(u, memory)
                memory = expected.memory
                dev = compare(DPTC, got, expected)
                worst = max(worst, float(dev["duty"]), float(dev["alloc"]))
                assert dev["duty"] <= TOLERANCE and dev["alloc"] <= TOLERANCE, (trial, params, u, got, expected)
                assert not dev["strategy"] and not dev["alloc_index"], (trial, params, u, got, expected)
                assert dev["omega_lim"] <= 1e-12, (trial, params, u, got, expected)
                idx = expected.alloc_index
                coverage[(expected.strategy, "end" if idx == params.n_alloc else min(idx, 1))] += 1
    print(f"\nalloc_set {alloc_set}, speed_limit {speed_limit}: max |duty|, |T_ref_phase| deviation {worst:.2e}")
    if speed_limit == 0:
        assert coverage[(PWM_DITC, -1)] == 0, coverage  # never falls back
    else:
        assert coverage[(PWM_DITC, -1)] >= 10, coverage
    for key in ((DPTC, -1), (DPTC, 0), (DPTC, "end")):
        assert coverage[key] >= 10, (key, coverage)


def test_symmetric_set_is_reachable_and_starts_at_constant_flux(controller_tables, controller_geometry):
    """On random commutation states: j = 0 keeps the moving phase at its constant-flux torque unless
    the other phase cannot take the rest; every candidate sums to T_ref and stays in both ranges."""
    rng = random.Random(7)
    oracle = Oracle(controller_tables, Params(alloc_set=1, control_mode=1))
    kept = 0
    for _ in range(2000):
        u = commutation_inputs(rng, False, controller_geometry)
        ph = oracle.phases(u, random_duty(rng, False))
        inc, out, _ = oracle.roles(ph)
        if not oracle.commutating(ph, (inc, out, 0)):
            continue
        b_in, b_out = oracle.bounds(ph[inc]), oracle.bounds(ph[out])
        T_ref = u.T_ref_in
        reachable = b_in["min"] + b_out["min"] <= T_ref <= b_in["max"] + b_out["max"]
        cands = oracle.dptc_candidates(T_ref, b_in, b_out, 10)
        for T_in, T_out in cands:
            assert T_in + T_out == pytest.approx(T_ref, abs=1e-12)
            if reachable:
                assert b_in["min"] - 1e-12 <= T_in <= b_in["max"] + 1e-12
                assert b_out["min"] - 1e-12 <= T_out <= b_out["max"] + 1e-12
        lam = T_ref - (b_in["const"] + b_out["const"])
        T_in0, T_out0 = cands[0]
        if lam >= 0:  # the incoming phase keeps its flux, unless the outgoing one cannot take the rest
            if T_in0 == pytest.approx(b_in["const"], abs=1e-12):
                kept += 1
            else:
                assert T_out0 == pytest.approx(b_out["max"], abs=1e-12) or T_in0 == cands[-1][0]
        else:  # the outgoing phase keeps its flux, unless the incoming one cannot take the rest
            if T_out0 == pytest.approx(b_out["const"], abs=1e-12):
                kept += 1
            else:
                assert T_in0 == pytest.approx(b_in["min"], abs=1e-12) or T_out0 == cands[-1][1]
    assert kept > 100, kept  # the unclamped case is common, so the check above is not vacuous


def analytic_boundary_rpm(T_ref: float, theta_on: float) -> float:
    """The speed boundary from machine-model.md's formulas (not the tables): the current at
    x_c = theta_on + 15 deg that makes T_ref, its flux, and (U_dc + R i)(S - x_c)/psi."""
    S, Lq, Lsat, Ld, Im, psim, U, R = math.radians(22.5), 0.023, 0.030, 0.30, 15.0, 0.85, 300.0, 0.9
    K1 = psim - Lsat * Im
    K2 = (Ld - Lsat) / K1
    x = theta_on + math.radians(15.0)
    u = x / S
    g, dg = 3 * u * u - 2 * u**3, 6.0 / S * (u - u * u)

    def torque(i: float) -> float:
        return dg * (0.5 * (Lsat - Lq) * i * i + K1 * (i - (1 - math.exp(-K2 * i)) / K2))

    i = brentq(lambda c: torque(c) - T_ref, 1e-6, 50.0)
    psi = Lq * i + g * ((Lsat - Lq) * i + K1 * (1 - math.exp(-K2 * i)))
    return (U + R * i) * (S - x) / psi * 30.0 / math.pi


@pytest.mark.physics
def test_speed_boundary_depends_on_the_operating_point_only(controller_fmu):
    """speed_limit = 2: the reported omega_lim does not move with the sampled currents or angle,
    and equals the analytic boundary within the coarse tables' interpolation error (1 %)."""
    rng = random.Random(3)
    theta_on = math.radians(2.0)
    with FmuController(controller_fmu) as fmu:
        for T_ref in (2.0, 5.1, 8.0):
            seen = set()
            for _ in range(20):
                fmu.start(Params(control_mode=1, speed_limit=2, theta_on=theta_on))
                u = Inputs(
                    tuple(rng.uniform(0, 8) for _ in range(3)), rng.uniform(0, 6.3), rng.uniform(0, 90), 0, T_ref
                )
                seen.add(fmu.period(u)["omega_lim"])
            assert len(seen) == 1, seen
            rpm = seen.pop() * 30.0 / math.pi
            expected = analytic_boundary_rpm(T_ref, theta_on)
            print(f"\nspeed boundary at {T_ref} N.m, theta_on 2 deg: FMU {rpm:.1f} rpm, analytic {expected:.1f} rpm")
            assert rpm == pytest.approx(expected, rel=0.01)


def test_defaults_are_the_spec_reading_and_the_per_period_limit(controller_fmu):
    md = read_model_description(str(controller_fmu))
    start = {v.name: v.start for v in md.modelVariables}
    assert start["alloc_set"] == "0" and start["speed_limit"] == "1"
    assert Params().alloc_set == 0 and Params().speed_limit == 1
