"""DPTCController driving SRMPlant: held speed 400 rpm, torque mode, T_ref = 5 N.m, carrier PWM,
Jacobi coupling (one-period computation delay) with delay compensation on, unless a case says
otherwise. Figures of merit per torque-control.md over whole electrical periods (45 deg mech) in
steady state, from the plant's exact intra-step T_e min/max/mean, T_e^2 mean and sum(i^2) mean."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from controller_oracle import DITC, DPTC, FCS_MPTC, PWM_DITC
from srm_cosim.fmi.fmu import Fmu
from srm_cosim.machine.geometry import Geometry
from srm_cosim.machine.speed import rpm_to_rad_per_s

NAMES = {DITC: "DITC", FCS_MPTC: "FCS-MPTC", PWM_DITC: "PWM-DITC", DPTC: "DPTC"}
PLANT_OUT = ["i[1]", "i[2]", "i[3]", "theta", "omega", "T_e_mean", "T_e_min", "T_e_max", "T_e_sq_mean", "i_sq_mean"]
SAMPLED = ["i[1]", "i[2]", "i[3]", "theta", "omega"]  # what the controller samples from the plant
DUTIES = ["duty[1]", "duty[2]", "duty[3]"]


@dataclass
class Figures:
    T_avg: float
    K_pk: float  # %
    K_rms: float  # %
    I_cu: float  # A
    i_peak: float  # A, largest sampled phase current
    fallback: float  # share of periods in which DPTC ran PWM-DITC

    def row(self, label: str) -> str:
        return (
            f"{label:<34} T_avg {self.T_avg:6.3f} N.m  K_pk {self.K_pk:6.2f} %  K_rms {self.K_rms:5.2f} %  "
            f"I_cu {self.I_cu:6.4f} A  i_peak {self.i_peak:5.3f} A  fallback {100 * self.fallback:4.1f} %"
        )


def closed_loop(
    plant_fmu: Path,
    controller_fmu: Path,
    geometry: Geometry,
    method: int,
    *,
    delay_compensation: bool = True,
    speed_rpm: float = 400.0,
    T_ref: float = 5.0,
    Ts: float = 1e-4,
    periods: int = 8,
    settle: float = 0.06,
    controller: dict | None = None,
) -> Figures:
    """Jacobi: at t_k both FMUs' outputs are read, the controller gets the plant's samples and the
    plant the duties the controller computed over the previous step; then both step."""
    omega = rpm_to_rad_per_s(speed_rpm)
    steps_per_period = geometry.electrical_period / omega / Ts
    n_measure = int(round(periods * steps_per_period))
    assert abs(n_measure - periods * steps_per_period) < 1e-6, "window must hold whole electrical periods"
    n_settle = int(round(settle / Ts))
    rows, strategies = [], []
    with Fmu(plant_fmu, "plant", logging_on=True) as plant, Fmu(controller_fmu, "controller", logging_on=True) as ctrl:
        plant.initialize({"speed_mode": 1, "pwm_mode": 1, "T_pwm": Ts})
        plant.set({"omega_set": omega})
        ctrl.initialize(
            {
                "method": method,
                "control_mode": 1,
                "Ts": Ts,
                "delay_compensation": delay_compensation,
                **(controller or {}),
            }
        )
        ctrl.set({"T_ref_in": T_ref})
        for k in range(n_settle + n_measure):
            y = dict(zip(PLANT_OUT, plant.get_reals(PLANT_OUT)))
            duty = ctrl.get_reals(DUTIES)
            ctrl.set_reals(SAMPLED, [y[n] for n in SAMPLED])
            plant.set_reals(DUTIES, duty)
            ctrl.do_step(Ts)
            plant.do_step(Ts)
            if k >= n_settle:
                rows.append(plant.get_reals(PLANT_OUT))
                strategies.append(ctrl.get("strategy"))
    a = dict(zip(PLANT_OUT, np.array(rows).T))
    T_avg = a["T_e_mean"].mean()
    return Figures(
        T_avg=T_avg,
        K_pk=(a["T_e_max"].max() - a["T_e_min"].min()) / T_avg * 100.0,
        K_rms=math.sqrt(max(0.0, a["T_e_sq_mean"].mean() - T_avg**2)) / T_avg * 100.0,
        I_cu=math.sqrt(a["i_sq_mean"].mean()),
        i_peak=max(a[n].max() for n in ("i[1]", "i[2]", "i[3]")),
        fallback=float(np.mean(np.array(strategies) == PWM_DITC)) if method == DPTC else 0.0,
    )


@pytest.fixture(scope="module")
def loop(plant_fmu, controller_fmu, plant_geometry) -> Callable[..., Figures]:
    """closed_loop(method, **options) on the FMUs under test."""
    return partial(closed_loop, plant_fmu, controller_fmu, plant_geometry)


@pytest.fixture(scope="module")
def figures(loop) -> dict:
    runs = {name: loop(method) for method, name in NAMES.items()}
    runs["DPTC, delay compensation off"] = loop(DPTC, delay_compensation=False)
    print("\n400 rpm held, torque mode, T_ref = 5 N.m, carrier PWM, Jacobi (one-period delay):")
    for label, fig in runs.items():
        print(fig.row(label))
    return runs


@pytest.mark.physics
@pytest.mark.parametrize("name", ["PWM-DITC", "DPTC"])
def test_mean_torque_within_3_percent_of_the_reference(figures, name):
    assert figures[name].T_avg == pytest.approx(5.0, rel=0.03)


# The spec's defaults make two methods miss the 3 % band in torque mode; the two tests after these
# show why (and that the cause, not the implementation, sets the number). Strict: if they start to
# pass, someone changed the method and must look again.
@pytest.mark.physics
@pytest.mark.xfail(
    strict=True,
    reason="sampled hysteresis: at 10 kHz a +1 period raises T by ~0.6 N.m, 3x the "
    "band, and the freewheel decay is slow, so the mean sits ~4 % above T_ref",
)
def test_mean_torque_within_3_percent_of_the_reference_DITC(figures):
    assert figures["DITC"].T_avg == pytest.approx(5.0, rel=0.03)


@pytest.mark.physics
def test_mean_torque_within_3_percent_of_the_reference_FCS_MPTC(figures):
    assert figures["FCS-MPTC"].T_avg == pytest.approx(5.0, rel=0.03)


@pytest.mark.physics
def test_ditc_bias_is_the_sampling_of_its_hysteresis(figures, loop):
    bias_10k = figures["DITC"].T_avg / 5.0 - 1.0
    bias_40k = loop(DITC, Ts=2.5e-5).T_avg / 5.0 - 1.0
    print(f"\nDITC mean torque error: {100 * bias_10k:+.2f} % at 10 kHz, {100 * bias_40k:+.2f} % at 40 kHz")
    assert bias_10k > 0.03 and abs(bias_40k) < 0.01


@pytest.mark.physics
def test_fcs_mptc_bias_is_its_copper_weight(figures, loop):
    """The copper term trades torque for current: the optimum sits about lambda_i/2*d(i^2)/dT below
    T_ref. The spec's lambda_i = 0.05 puts FCS-MPTC 4.7 % below its reference; the default 0.02
    (a revisited CHOICE, docs/controller.md) keeps it within 3 %, and 0 within 1 %."""
    bias = figures["FCS-MPTC"].T_avg / 5.0 - 1.0
    heavy = loop(FCS_MPTC, controller={"lambda_i": 0.05})
    unweighted = loop(FCS_MPTC, controller={"lambda_i": 0.0})
    print(
        f"\nFCS-MPTC mean torque error: {100 * (heavy.T_avg / 5.0 - 1.0):+.2f} % with lambda_i = 0.05 "
        f"(I_cu {heavy.I_cu:.3f} A), {100 * bias:+.2f} % with the default 0.02 "
        f"(I_cu {figures['FCS-MPTC'].I_cu:.3f} A), "
        f"{100 * (unweighted.T_avg / 5.0 - 1.0):+.2f} % with lambda_i = 0 (I_cu {unweighted.I_cu:.3f} A)"
    )
    assert heavy.T_avg / 5.0 - 1.0 < -0.03
    assert -0.03 < bias < 0.0
    assert unweighted.T_avg == pytest.approx(5.0, rel=0.01)
    assert unweighted.I_cu > figures["FCS-MPTC"].I_cu > heavy.I_cu  # the weight buys copper loss with torque


@pytest.mark.physics
def test_dptc_peak_ripple_is_below_fcs_mptc_and_ditc(figures):
    assert figures["DPTC"].K_pk < figures["FCS-MPTC"].K_pk
    assert figures["DPTC"].K_pk < figures["DITC"].K_pk


@pytest.mark.physics
def test_dptc_copper_loss_index_is_not_above_pwm_ditc(figures):
    assert figures["DPTC"].I_cu <= figures["PWM-DITC"].I_cu


@pytest.mark.physics
def test_turning_delay_compensation_off_increases_dptc_ripple(figures):
    on, off = figures["DPTC"], figures["DPTC, delay compensation off"]
    print(
        f"\nDPTC with the one-period delay: K_pk {on.K_pk:.2f} % compensated, {off.K_pk:.2f} % not; "
        f"K_rms {on.K_rms:.2f} % / {off.K_rms:.2f} %"
    )
    assert off.K_pk > 1.5 * on.K_pk
    assert off.K_rms > 1.5 * on.K_rms
