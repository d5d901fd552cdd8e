"""Properties of the controller's methods that must hold for every state, checked on the FMU
(and, for the parts the FMU does not output, such as DPTC's whole allocation set, on the oracle
that agrees with it, tests/test_controller_oracle.py)."""

from __future__ import annotations

import math
import random

import pytest

from controller_oracle import DPTC, FCS_MPTC, PWM_DITC, FmuController, Inputs, Oracle, Params
from srm_cosim.machine.geometry import Geometry
from srm_cosim.machine.speed import rad_per_s_to_rpm
from test_controller_oracle import commutation_inputs, random_inputs

STATES = 1000


def states(seed: int, geometry: Geometry, n: int = STATES):
    rng = random.Random(seed)
    for _ in range(n):
        sampler = commutation_inputs if rng.random() < 0.7 else random_inputs
        yield sampler(rng, False, geometry), tuple(rng.uniform(-1.0, 1.0) for _ in range(3))


def commutation_of(oracle: Oracle, u: Inputs, duty_prev):
    """Phases, roles and bounds of a state in DPTC commutation below the speed limit, else None."""
    ph = oracle.phases(u, duty_prev)
    roles = oracle.roles(ph)
    if not oracle.commutating(ph, roles) or u.omega > oracle.speed_limit(ph[roles[1]]):
        return None
    return ph, roles, oracle.bounds(ph[roles[0]]), oracle.bounds(ph[roles[1]])


@pytest.mark.physics
def test_every_dptc_candidate_sums_to_T_ref_and_is_reachable(controller_tables, controller_fmu, controller_geometry):
    oracle = Oracle(controller_tables, Params(control_mode=1))
    checked = reachable = 0
    worst_sum = worst_bound = 0.0
    with FmuController(controller_fmu) as fmu:
        for u, duty_prev in states(11, controller_geometry):
            found = commutation_of(oracle, u, duty_prev)
            if found is None:
                continue
            ph, roles, b_in, b_out = found
            T_ref = min(12.0, max(0.0, u.T_ref_in))
            for T_in, T_out in oracle.dptc_candidates(T_ref, b_in, b_out, 10):
                worst_sum = max(worst_sum, abs(T_in + T_out - T_ref))
                if b_in["min"] + b_out["min"] <= T_ref <= b_in["max"] + b_out["max"]:
                    # reachable in one period: each candidate lies in each phase's range
                    worst_bound = max(
                        worst_bound, b_in["min"] - T_in, T_in - b_in["max"], b_out["min"] - T_out, T_out - b_out["max"]
                    )
                    reachable += 1
            # the FMU's chosen allocation sums to T_ref as well
            fmu.start(Params(control_mode=1), duty_prev)
            got = fmu.period(u)
            assert got["strategy"] == DPTC and got["alloc_index"] >= 0
            alloc = got[f"T_ref_phase[{roles[0] + 1}]"] + got[f"T_ref_phase[{roles[1] + 1}]"]
            assert alloc == pytest.approx(got["T_ref"], abs=1e-12)
            checked += 1
    print(
        f"\n{checked} commutation states, {reachable} candidates with T_ref reachable: "
        f"max |sum - T_ref| {worst_sum:.1e} N.m, max excursion beyond a phase bound {worst_bound:.1e} N.m"
    )
    assert checked >= 300 and reachable >= 1000
    assert worst_sum <= 1e-12
    assert worst_bound <= 1e-12


@pytest.mark.physics
@pytest.mark.parametrize("method", [FCS_MPTC, pytest.param(DPTC, marks=pytest.mark.slow)], ids=["FCS-MPTC", "DPTC"])
def test_the_chosen_candidate_respects_i_max_when_a_feasible_one_exists(
    method, controller_tables, controller_fmu, controller_geometry
):
    """The candidates do not depend on i_max, only their cost does: for each state i_max is put
    between the smallest and the largest predicted peak current of its candidates, so the limit
    always binds, and the FMU must then pick a candidate below it."""
    oracle = Oracle(controller_tables, Params(method=method, control_mode=1))
    binding = 0
    with FmuController(controller_fmu) as fmu:
        for u, duty_prev in states(12, controller_geometry, 1000 if method == FCS_MPTC else 3000):
            if method == FCS_MPTC:
                duty_prev = tuple(float(round(d)) for d in duty_prev)  # switching states only
            ph = oracle.phases(u, duty_prev)
            roles = oracle.roles(ph)
            q_in, q_out = ph[roles[0]], ph[roles[1]]
            if method == DPTC:
                found = commutation_of(oracle, u, duty_prev)
                if found is None:
                    continue
                _, _, b_in, b_out = found
                T_ref = min(12.0, max(0.0, u.T_ref_in))
                cands = oracle.dptc_candidates(T_ref, b_in, b_out, 10)
                peaks = [
                    max(
                        oracle.current_next(q_in, oracle.flux_target(q_in, a)),
                        oracle.current_next(q_out, oracle.flux_target(q_out, b)),
                    )
                    for a, b in cands
                ]
            else:
                cands = [(a, b) for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)]
                peaks = [
                    max(
                        oracle.current_next(q_in, oracle.flux_next(q_in, a)),
                        oracle.current_next(q_out, oracle.flux_next(q_out, b)),
                    )
                    for a, b in cands
                ]
            if max(peaks) - min(peaks) < 0.05 or min(peaks) <= 0.0:
                continue
            i_max = 0.5 * (min(peaks) + max(peaks))
            binding += 1
            fmu.start(Params(method=method, control_mode=1, i_max=i_max), duty_prev)
            got = fmu.period(u)
            if method == DPTC:
                chosen = got["alloc_index"]
            else:
                chosen = cands.index((got[f"duty[{roles[0] + 1}]"], got[f"duty[{roles[1] + 1}]"]))
            assert peaks[chosen] <= i_max, (u, i_max, peaks)
    print(f"\n{binding} states with i_max set between the candidates' smallest and largest peak current")
    assert binding >= 100


@pytest.mark.physics
@pytest.mark.slow
def test_with_n_alloc_1_the_dptc_fast_end_is_the_pwm_ditc_choice(
    controller_tables, controller_fmu, controller_geometry
):
    oracle = Oracle(controller_tables, Params(control_mode=1, n_alloc=1))
    fast = slow = 0
    worst = 0.0
    with FmuController(controller_fmu, "dptc") as dptc, FmuController(controller_fmu, "pwm") as pwm:
        for u, duty_prev in states(13, controller_geometry, 3000):
            found = commutation_of(oracle, u, duty_prev)
            if found is None:
                continue
            _, _, b_in, b_out = found
            T_ref = min(12.0, max(0.0, u.T_ref_in))
            fast_end = oracle.dptc_candidates(T_ref, b_in, b_out, 1)[-1]
            pwm_choice = oracle.pwm_ditc_allocation(T_ref, b_in, b_out)
            assert fast_end == pytest.approx(pwm_choice, abs=1e-12)
            dptc.start(Params(control_mode=1, n_alloc=1), duty_prev)
            pwm.start(Params(method=PWM_DITC, control_mode=1), duty_prev)
            a, b = dptc.period(u), pwm.period(u)
            if a["alloc_index"] == 1:
                fast += 1
                for key in ("duty[1]", "duty[2]", "duty[3]", "T_ref_phase[1]", "T_ref_phase[2]", "T_ref_phase[3]"):
                    worst = max(worst, abs(a[key] - b[key]))
            else:
                slow += 1
    print(
        f"\nn_alloc = 1: {fast} states chose the fast end (max deviation from PWM-DITC {worst:.1e}), "
        f"{slow} the slow end"
    )
    assert fast >= 50 and slow >= 50
    assert worst <= 1e-9


@pytest.mark.physics
@pytest.mark.slow
def test_fcs_mptc_returns_the_brute_force_argmin(controller_tables, controller_fmu, controller_geometry):
    params = Params(method=FCS_MPTC, control_mode=1, lambda_sw=0.3)
    oracle = Oracle(controller_tables, params)
    chosen_states = set()
    pairs = {(a, b) for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)}  # every switching pair
    with FmuController(controller_fmu) as fmu:
        for u, duty_prev in states(14, controller_geometry):
            duty_prev = tuple(float(round(d)) for d in duty_prev)
            fmu.start(params, duty_prev)
            got = fmu.period(u)
            ph = oracle.phases(u, duty_prev)
            inc, out, third = oracle.roles(ph)
            T_ref = min(12.0, max(0.0, u.T_ref_in))

            def cost(s_in: float, s_out: float) -> float:
                """J of one switching pair, each phase simulated one period on its own."""
                duty = [-1.0, -1.0, -1.0]
                duty[inc], duty[out] = s_in, s_out
                psi = [oracle.flux_next(q, d) for q, d in zip(ph, duty)]
                T = sum(oracle.torque_next(q, f) for q, f in zip(ph, psi))
                i = [oracle.current_next(ph[k], psi[k]) for k in (inc, out)]
                return (
                    (T_ref - T) ** 2
                    + params.lambda_i * (i[0] ** 2 + i[1] ** 2)
                    + params.lambda_sw * (abs(s_in - duty_prev[inc]) + abs(s_out - duty_prev[out]))
                    + sum(oracle.penalty(x, params.i_max) for x in i)
                )

            all_costs = {pair: cost(*pair) for pair in pairs}
            pick = (got[f"duty[{inc + 1}]"], got[f"duty[{out + 1}]"])
            assert got[f"duty[{third + 1}]"] == -1.0
            assert all_costs[pick] <= min(all_costs.values()) + 1e-12, (u, pick, all_costs)
            chosen_states.add(pick)
    assert chosen_states == pairs  # each of the nine pairs was the argmin of some state


def test_strategy_switches_with_hysteresis_around_omega_lim(controller_fmu, open_fmu):
    """Outgoing phase 1 at 18 deg with 5 A, incoming phase 2 at 3 deg with 3 A: omega is driven up
    through omega_lim and back down; the angle stays mid-sector so the roles never change."""
    fmu = open_fmu(controller_fmu, {"method": DPTC, "control_mode": 1})
    theta = math.radians(18.0)
    fmu.set({"i[1]": 5.0, "i[2]": 3.0, "i[3]": 0.0, "theta": theta, "T_ref_in": 5.0})
    fmu.set({"omega": 1.0})
    fmu.do_step(1e-4)
    omega_lim = fmu.get("omega_lim")
    assert 20.0 < omega_lim < 200.0
    up = [omega_lim * f for f in (0.5, 0.9, 0.99, 1.001, 1.2, 1.5)]
    down = [omega_lim * f for f in (1.2, 1.0, 0.95, 0.91, 0.899, 0.5)]
    seen = []
    for omega in up + down:
        fmu.set({"omega": omega})
        fmu.do_step(1e-4)
        assert fmu.get("omega_lim") == pytest.approx(omega_lim, rel=1e-12)
        seen.append(fmu.get("strategy"))
    print(
        f"\nomega_lim = {omega_lim:.3f} rad/s ({rad_per_s_to_rpm(omega_lim):.1f} rpm); strategy along "
        f"omega/omega_lim {[round(w / omega_lim, 3) for w in up + down]}: {seen}"
    )
    assert seen == [4, 4, 4, 3, 3, 3] + [3, 3, 3, 3, 4, 4]
    assert any("falls back to PWM-DITC" in m for m in fmu.messages)
    assert any("resumes" in m for m in fmu.messages)
