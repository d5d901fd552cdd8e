"""The reference cases users gate CI on, defined once: the plant alone at held speed under a
prescribed commutation law, the controller alone replaying a closed loop's plant outputs, and the
closed loop itself. Each case knows its folder, its inputs, its tolerances and its scenario;
reference.py runs them and writes or checks the files (docs/reference-traces.md)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from srm_cosim.drive.operating_point import table_scenario
from srm_cosim.drive.scenario import METHODS, Profile, Scenario
from srm_cosim.errors import UserError
from srm_cosim.machine.geometry import Geometry
from srm_cosim.machine.speed import rpm_to_rad_per_s
from srm_cosim.traces.compare import Options

PLANT_MODEL = "SRMPlant"
CONTROLLER_MODEL = "DPTCController"
DRIVE = "drive"  # the folder of the closed-loop cases
STEP = 1e-4  # 10 kHz, the drive's control period and the plant's carrier period
LOAD = 5.0  # N.m, the paper's operating point
METHOD_KEYS = {number: key for key, number in METHODS.items()}
# What the FMUs ignore but the FMI cross-check layout asks for: both are fixed-step.
REL_TOL = 1e-6

# ---------------------------------------------------------------------------------- tolerances
# Per signal: (pattern, strict atol, strict rtol, tube dt [s], tube dy [signal unit]).
# Strict allows last-bit noise only: the same build on the same platform is deterministic.
# Tube: dy is the power of ten at or above 1000 times the largest deviation of a -O0, -O3 or
# fused-multiply-add build from the -O2 references over the case family (build_scripts/
# reference_spread.py; docs/reference-traces.md, "Tolerances"), and stays at least 1e5 times
# below what R +1 % does to every signal R acts on. dt is 0: the FMUs run on the reference's own
# grid, and a tube one step wide would pass a duty applied one step late.
STRICT_ATOL = 1e-12
STRICT_RTOL = 1e-12
Tolerance = tuple[str, float, float, float, float]


def _real(pattern: str, dy: float) -> Tolerance:
    return (pattern, STRICT_ATOL, STRICT_RTOL, 0.0, dy)


def _exact(pattern: str) -> Tolerance:
    """An integer output (a method, an allocation index): the same or not."""
    return (pattern, 0.0, 0.0, 0.0, 0.0)


PLANT_TOLERANCES: tuple[Tolerance, ...] = (
    _real("i[*]", 1e-11),
    _real("psi[*]", 1e-12),
    _real("T_phase[*]", 1e-10),
    _real("v_mean[*]", 1e-8),
    _real("T_e*", 1e-10),
    _real("i_sq_mean", 1e-10),
    _real("theta", 1e-12),
    _real("omega", 1e-12),
    _real("P_cu", 1e-10),
    _real("E_*", 1e-11),
    _real("W_field", 1e-11),
    _real("i_sense[*]", 1e-11),  # as i (the ideal sensor reads it exactly)
    _real("u_dc", 1e-12),
)
CONTROLLER_TOLERANCES: tuple[Tolerance, ...] = (
    _real("duty[*]", 1e-11),
    _real("T_ref_phase[*]", 1e-11),
    _real("T_ref", 1e-12),
    _real("T_est", 1e-12),
    _real("omega_lim", 1e-10),
    _exact("strategy"),
    _exact("alloc_index"),
    _real("i_meas[*]", 1e-11),  # the readings: the inputs themselves with the ideal chain
    _real("theta_meas", 1e-12),
    _real("omega_est", 1e-12),
)
# In the closed loop a last-bit difference is fed back and grows over the run.
DRIVE_PLANT_TOLERANCES: tuple[Tolerance, ...] = (
    _real("i[*]", 1e-9),
    _real("psi[*]", 1e-10),
    _real("T_e*", 1e-9),
    _real("i_sq_mean", 1e-8),
    _real("theta", 1e-10),
    _real("omega", 1e-10),
)
DRIVE_CONTROLLER_TOLERANCES: tuple[Tolerance, ...] = (
    _real("duty[*]", 1e-9),
    _real("T_ref", 1e-10),
    _real("T_est", 1e-9),
    _real("omega_lim", 1e-4),  # a quotient with the outgoing flux: DPTC's spread is 2.2e-8 rad/s
    _exact("strategy"),
    _exact("alloc_index"),
)


def options_for(
    tolerances: Sequence[Tolerance], start: float, stop: float, step: float, start_values: dict[str, Any] | None = None
) -> Options:
    return Options(
        start_time=start,
        stop_time=stop,
        step_size=step,
        rel_tol=REL_TOL,
        strict=[(p, a, r) for p, a, r, _, _ in tolerances],
        tube=[(p, t, y) for p, _, _, t, y in tolerances],
        start_values=dict(start_values or {}),
    )


def steps_are_exact(start: float, stop: float, step: float) -> bool:
    """Whether (stop - start) / step, in binary floating point, is a whole number: the check
    importers make before they run a case (fmusim: the output interval must divide the duration;
    0.0375 / 1e-4 is 374.99999999999994, refused), and the count every importer then steps."""
    quotient = (stop - start) / step
    return quotient == round(quotient)


def grid_stop(duration: float, step: float = STEP, multiple: int = 1) -> float:
    """A duration on the step grid: k*h for the first k at or after round(duration / h), a
    multiple of `multiple` (a decimated case keeps its last point), whose k*h / h is exactly k in
    binary floating point (steps_are_exact), so that every importer runs the same k steps."""
    k = int(round(duration / step))
    while k % multiple or not steps_are_exact(0.0, k * step, step):
        k += 1
    return k * step


# ---------------------------------------------------------------------------------- the plant alone
# The commutation law: each phase at a fixed positive duty for the first 20 of its 45 deg from
# unaligned, then -1 for the rest (its flux falls to zero and the diode clamp holds it there).
CONDUCTION_SHARE = 20.0 / 45.0
# The volt-seconds over the conduction angle, the same at every speed so that each case reaches
# the same flux (about 0.6 Wb, a 5.5 to 7 A peak: the drive's working range, into saturation).
CONDUCTION_FLUX = 0.6  # Wb
PLANT_PERIODS = 1.5  # every phase conducts and is demagnetised; phase 1 conducts again


@dataclass(frozen=True)
class PlantCase:
    """SRMPlant alone at a held speed under the commutation law, carrier or average PWM."""

    speed_rpm: float
    pwm: str  # "carrier" or "average"
    model: str = PLANT_MODEL
    tolerances: tuple[Tolerance, ...] = PLANT_TOLERANCES

    @property
    def name(self) -> str:
        return f"held_{self.speed_rpm:g}rpm_{self.pwm}"

    @property
    def folder(self) -> str:
        return f"{self.model}/{self.name}"

    @property
    def omega(self) -> float:
        return rpm_to_rad_per_s(self.speed_rpm)

    def stop_time(self, geometry: Geometry) -> float:
        return grid_stop(PLANT_PERIODS * geometry.period_time(self.speed_rpm))

    def duty_on(self, geometry: Geometry, U_dc: float) -> float:
        """The fixed duty that applies CONDUCTION_FLUX volt-seconds over the conduction angle."""
        return CONDUCTION_FLUX / (U_dc * CONDUCTION_SHARE * geometry.period_time(self.speed_rpm))

    def start_values(self) -> dict[str, Any]:
        # omega_0 too, so a tool that starts the held mechanics from omega_0 agrees
        return {"speed_mode": 1, "pwm_mode": 1 if self.pwm == "carrier" else 0, "omega_0": self.omega}

    def inputs(self, geometry: Geometry, U_dc: float) -> dict[str, np.ndarray]:
        """time and the FMU's inputs at every communication point t_0..t_N (the value at t_k is
        applied over [t_k, t_k+h]); the angle of the law is the held speed times t_k."""
        n = int(round(self.stop_time(geometry) / STEP))
        t = np.arange(n + 1) * STEP
        theta = self.omega * t
        signals: dict[str, np.ndarray] = {"time": t}
        d = self.duty_on(geometry, U_dc)
        for p in range(geometry.phases):
            x = np.mod(theta - p * geometry.stroke, geometry.electrical_period)
            signals[f"duty[{p + 1}]"] = np.where(x < CONDUCTION_SHARE * geometry.electrical_period, d, -1.0)
        signals["T_load"] = np.zeros_like(t)
        signals["omega_set"] = np.full_like(t, self.omega)
        return signals

    def describe(self, geometry: Geometry, U_dc: float) -> str:
        return (
            f"{self.model} alone at a held {self.speed_rpm:g} rpm, {self.pwm} PWM: each phase at duty "
            f"{self.duty_on(geometry, U_dc):.6g} for {CONDUCTION_SHARE * 45:g} of its 45 deg from unaligned, then -1"
        )


PLANT_CASES = tuple(PlantCase(rpm, pwm) for pwm in ("carrier", "average") for rpm in (200.0, 400.0, 800.0))


# ---------------------------------------------------------------------------------- scenarios
def profile_text(profile: Profile) -> str | float:
    """A profile as the command line writes it: a number, or <time>:<value> steps."""
    if profile.interpolate:
        raise UserError("a reference case cannot use a CSV profile: write it as steps")
    if profile.is_constant and profile.times == (0.0,):
        return profile.values[0]
    return ",".join(f"{t!r}:{v!r}" for t, v in zip(profile.times, profile.values))


@dataclass(frozen=True)
class DriveCase:
    """A closed loop of plant and controller through run_drive, recorded at `decimation`."""

    name: str
    scenario: Scenario
    coupling: str = "jacobi"
    decimation: int = 1
    plant_outputs: tuple[str, ...] = ()
    controller_outputs: tuple[str, ...] = ()
    note: str = ""

    @property
    def folder(self) -> str:
        return f"{DRIVE}/{self.name}"

    def record(self) -> dict[str, list[str]]:
        """The master's `record`: an FMU with no list here records every output."""
        chosen = {"plant": self.plant_outputs, "controller": self.controller_outputs}
        return {name: list(outputs) for name, outputs in chosen.items() if outputs}

    def describe(self) -> str:
        s = self.scenario
        return (
            f"closed loop {METHOD_KEYS[s.method]}, speed {profile_text(s.speed)} rpm, load {profile_text(s.load)} N.m, "
            f"{s.speed_mode} mechanics, {s.pwm} PWM, {self.coupling} coupling, {s.stop_time:g} s"
            + (f", every {self.decimation}th point" if self.decimation > 1 else "")
        )


# The closed loop records what a regression would show in: the states (currents, fluxes, angle,
# speed), the exact per-step torque and copper-loss statistics the figures of merit come from,
# and the controller's decisions (duties, torque reference and estimate, speed limit, strategy).
# Left out: what follows from these within one step (phase torques, v_mean, P_cu, energies).
DRIVE_PLANT_OUTPUTS = (
    "i[1]",
    "i[2]",
    "i[3]",
    "psi[1]",
    "psi[2]",
    "psi[3]",
    "T_e_mean",
    "T_e_min",
    "T_e_max",
    "i_sq_mean",
    "theta",
    "omega",
)
DRIVE_CONTROLLER_OUTPUTS = ("duty[1]", "duty[2]", "duty[3]", "T_ref", "T_est", "omega_lim", "strategy", "alloc_index")
DRIVE_PERIODS = 1.5  # from the operating point: every phase commutates, half of them twice


def table_case(method: int, speed_rpm: float, geometry: Geometry) -> DriveCase:
    """One of the paper's table scenarios (drive.operating_point.table_scenario), cut to DRIVE_PERIODS."""

    scenario = table_scenario(method, speed_rpm, grid_stop(DRIVE_PERIODS * geometry.period_time(speed_rpm)))
    return DriveCase(
        f"{METHOD_KEYS[method]}_{speed_rpm:g}rpm",
        scenario,
        plant_outputs=DRIVE_PLANT_OUTPUTS,
        controller_outputs=DRIVE_CONTROLLER_OUTPUTS,
    )


# A speed step and a load step on free mechanics: the speed loop saturates (T_ref at T_max),
# DPTC falls back to PWM-DITC during the acceleration, and the load step pulls the speed down.
# Recorded every DYNAMIC_DECIMATION-th point: the PI loop acts over tens of ms, and with free
# mechanics theta and omega integrate every torque difference of the skipped steps, so a
# deviation there still shows at the next kept point.
DYNAMIC_DECIMATION = 5
DYNAMIC_CASE = DriveCase(
    "dptc_speed_and_load_steps",
    Scenario(
        method=4,
        speed=Profile.parse("0:300,0.05:500", "--speed"),
        load=Profile.parse("0:2,0.1:5", "--load"),
        stop_time=grid_stop(0.15, multiple=DYNAMIC_DECIMATION),  # 0.152 s: 0.15 / 1e-4 is not exact
        step_size=STEP,
    ),
    decimation=DYNAMIC_DECIMATION,
    plant_outputs=("i[1]", "i[2]", "i[3]", "psi[1]", "psi[2]", "psi[3]", "theta", "omega"),
    controller_outputs=("duty[1]", "duty[2]", "duty[3]", "T_ref", "strategy"),
)


def drive_cases(geometry: Geometry) -> list[DriveCase]:
    cases = [table_case(m, rpm, geometry) for rpm in (200.0, 400.0, 800.0) for m in (1, 2, 3, 4)]
    return [*cases, DYNAMIC_CASE]


# ---------------------------------------------------------------------------------- the controller alone
# Two electrical periods at 400 rpm (37.5 ms: 6 commutations), four at 800, and one step more:
# 0.0375 / 1e-4 is 374.99999999999994 in binary floating point, which fmusim refuses.
CONTROLLER_DURATION = grid_stop(0.0375)  # 0.0376 s


@dataclass(frozen=True)
class ControllerCase:
    """DPTCController alone, fed the plant outputs recorded in a closed loop (speed loop, Jacobi)
    that starts at its operating point: with Jacobi coupling the controller's inputs at t_k are
    the plant's outputs at t_k, so the replay reproduces the loop's controller outputs exactly."""

    method: int
    speed_rpm: float
    model: str = CONTROLLER_MODEL
    tolerances: tuple[Tolerance, ...] = CONTROLLER_TOLERANCES

    @property
    def name(self) -> str:
        return f"{METHOD_KEYS[self.method]}_{self.speed_rpm:g}rpm"

    @property
    def folder(self) -> str:
        return f"{self.model}/{self.name}"

    def drive(self) -> DriveCase:
        """The closed loop whose plant outputs drive the case, every controller output recorded."""

        return DriveCase(
            self.name,
            table_scenario(self.method, self.speed_rpm, CONTROLLER_DURATION),
            plant_outputs=("i[1]", "i[2]", "i[3]", "theta", "omega"),
            controller_outputs=(),  # () records every output
        )

    def start_values(self) -> dict[str, Any]:
        return self.drive().scenario.controller_parameters()

    def describe(self) -> str:
        return (
            f"{self.model} alone, {METHOD_KEYS[self.method]} (speed loop), fed the plant outputs of the closed loop "
            f"at {self.speed_rpm:g} rpm and {LOAD:g} N.m (Jacobi, from the operating point)"
        )


CONTROLLER_CASES = (*(ControllerCase(m, 400.0) for m in (1, 2, 3, 4)), ControllerCase(4, 800.0))
