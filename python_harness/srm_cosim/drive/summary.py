"""What `srm-cosim run` prints about a run: a header naming what actually ran (the FMUs of the
roles, the method only for a controller that has one, speed, load and control as the FMUs got
them, profiles as profiles), the figures of merit or why there are none, and whether the
figures' window was steady."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from srm_cosim.drive.metrics import Figures, rotor_angle
from srm_cosim.drive.run import DriveRun, WindowError, summarize
from srm_cosim.drive.scenario import Profile
from srm_cosim.drive.setup import FmuInfo
from srm_cosim.machine.speed import rad_per_s_array_to_rpm, rad_per_s_to_rpm

# The steady rule (docs/master.md, "Steady or not"), measured over the default window of 60 steady
# runs (the four methods at 50..800 rpm, 1, 5 and 10 N.m): the mean speed error stays within
# 2.4 rpm up to 400 rpm (DITC at 200 rpm and 10 N.m; PWM-DITC and DPTC within 0.41 rpm) and 6.2
# rpm at 800 rpm (DITC at 10 N.m, its slow integrator still closing in), while a 1 N.m load step
# shortly before the window leaves 2.2 to 6.4 rpm at 100..400 rpm: 1 % of the reference, with a
# 3 rpm floor above DITC's 2.4 rpm where 1 % is less. The same bound holds the spread of the
# per-period mean speeds of a free rotor: at most 2.0 rpm in those runs (1.8 rpm for DITC at
# 50 rpm), 20 rpm for torque control at free speed, which friction slows.
SPEED_ERROR_SHARE = 0.01
SPEED_ERROR_FLOOR_RPM = 3.0
# T_ref per electrical period: over those windows its means spread by at most 3.0 % (DITC at 800
# rpm and 10 N.m, T_ref 11.5 of T_max 12; 0.65 % below 800 rpm; PWM-DITC and DPTC 0.02 %), and by
# 9 to 105 % with a step's transient inside. Its raw max - min is no measure of drift: DITC's
# ripple alone spans up to 25 % of T_ref at 50 rpm and 1 N.m.
T_REF_DRIFT_SHARE = 0.05


def display_path(path: Path) -> str:
    """A file as the user would type it: relative to the working folder when inside it."""
    path = Path(path)
    try:
        return os.path.relpath(path) if path.resolve().is_relative_to(Path.cwd().resolve()) else str(path)
    except (OSError, ValueError):
        return str(path)


def _entry(info: FmuInfo, role: str | None) -> str:
    alias = "" if info.name == role else f" as {info.name}"
    where = (info.origin or display_path(info.path)) + ("" if role else ", no role")
    return f"{role + ' ' if role else ''}{info.model}{alias} ({where})"


def fmu_list(run: DriveRun) -> str:
    """The FMUs that ran: "plant SRMPlant (dist/SRMPlant.fmu), controller ... as hyst (...)", the
    roles first, then any FMU of the map without one."""
    setup = run.setup
    entries = [_entry(info, role) for role in ("plant", "controller") if (info := setup.fmu(role)) is not None]
    entries += [_entry(info, None) for name, info in setup.fmus.items() if setup.role_of(name) is None]
    return ", ".join(entries)


def held_speed(run: DriveRun) -> bool | None:
    """The plant's speed_mode as it ran (1: held at omega_set); None without a plant that has it."""
    plant = run.setup.fmu("plant")
    value = plant.parameter("speed_mode") if plant is not None else None
    return None if value is None else int(value) == 1


def control_mode(run: DriveRun) -> str | None:
    """ "speed" (the PI speed loop makes T_ref) or "torque" (T_ref = T_ref_in), as the controller
    ran; None for a controller without control_mode."""
    controller = run.setup.fmu("controller")
    value = controller.parameter("control_mode") if controller is not None else None
    return None if value is None else ("speed" if int(value) == 0 else "torque")


def speed_profile_applied(run: DriveRun) -> bool:
    """The scenario's speed reaches the run: as the speed loop's reference or as the held speed."""
    plant, controller = run.setup.fmu("plant"), run.setup.fmu("controller")
    to_loop = controller is not None and controller.driven_by_scenario("omega_ref") and control_mode(run) != "torque"
    to_plant = plant is not None and plant.driven_by_scenario("omega_set") and held_speed(run) is True
    return to_loop or to_plant


def load_torque_applied(run: DriveRun) -> bool:
    """The scenario's load reaches the plant's mechanics (free speed; held speed has no load)."""
    plant = run.setup.fmu("plant")
    return plant is not None and plant.driven_by_scenario("T_load") and held_speed(run) is False


def load_as_torque_reference(run: DriveRun) -> bool:
    controller = run.setup.fmu("controller")
    return controller is not None and controller.driven_by_scenario("T_ref_in") and control_mode(run) == "torque"


def _fed(info: FmuInfo, variable: str, profile: Profile, unit: str, rad_per_s: bool = False) -> tuple[str, str]:
    """The value an input ran with, and where it came from when not from the scenario's profile
    ("" when it did): ("400 rpm", "the map's motor.omega_set")."""
    feed = info.feed(variable)
    if feed is None or feed.kind == "scenario":
        return profile.describe(unit), ""
    if feed.kind == "map" and feed.value is not None:
        value = rad_per_s_to_rpm(feed.value) if rad_per_s else feed.value
        return f"{value:g} {unit}", f"the map's {info.name}.{variable}"
    if feed.kind == "connection":
        return f"from {feed.source}", ""
    return f"{info.name}.{variable} at its start value", ""


def _with(text: str, *notes: str) -> str:
    """text (note; note), leaving out empty notes."""
    kept = [n for n in notes if n]
    return f"{text} ({'; '.join(kept)})" if kept else text


def _speed_and_load(run: DriveRun) -> list[str]:
    """Speed, load and control as the FMUs got them (docs/master.md, "What srm-cosim run prints")."""
    s = run.scenario
    plant, controller = run.setup.fmu("plant"), run.setup.fmu("controller")
    held, mode = held_speed(run), control_mode(run)
    torque_reference = ""
    if mode == "torque" and controller is not None:
        value, source = _fed(controller, "T_ref_in", s.load, "N.m")
        torque_reference = _with(f"torque control, T_ref = {'load ' if not source else ''}{value}", source)
    if held and plant is not None:
        speed, source = _fed(plant, "omega_set", s.speed, "rpm", rad_per_s=True)
        if torque_reference:
            return [_with(f"held speed {speed}", source), f"{torque_reference} (no load torque at held speed)"]
        loop = "speed loop" if mode == "speed" else ""
        return [_with(f"held speed {speed}", source, loop, "the load is not applied at held speed")]
    parts = []
    if held is False and plant is not None:
        speed_loop = mode != "torque" and controller is not None and controller.feed("omega_ref") is not None
        if torque_reference:
            parts.append(torque_reference)
        if speed_loop and controller is not None:
            speed, source = _fed(controller, "omega_ref", s.speed, "rpm", rad_per_s=True)
            parts.append(_with(f"speed {speed}", source, "speed loop" if mode == "speed" else ""))
        else:
            omega_0 = plant.parameter("omega_0")
            start = f" from {rad_per_s_to_rpm(float(omega_0)):g} rpm" if omega_0 else " from standstill"
            parts.append(f"free speed{start}")
        if plant.feed("T_load") is not None:
            load, source = _fed(plant, "T_load", s.load, "N.m")
            parts.append(_with(f"load {load}", source))
        return parts
    # no plant role, or a plant without speed_mode: only what the scenario did reach
    if controller is not None and controller.driven_by_scenario("omega_ref") and mode != "torque":
        parts.append(f"speed {s.speed.describe('rpm')}")
    if torque_reference:
        parts.append(torque_reference)
    if plant is not None and plant.driven_by_scenario("T_load"):
        parts.append(f"load {s.load.describe('N.m')}")
    return parts or ["the scenario's speed and load reach no FMU (no plant or controller role takes them)"]


def run_title(run: DriveRun) -> str:
    """One line naming the run: the method (else the controller's model), speed, load and control,
    PWM, coupling; also the title of its figures."""
    parts = [run.label, *_speed_and_load(run)]
    plant = run.setup.fmu("plant")
    pwm = plant.parameter("pwm_mode") if plant is not None else None
    if pwm is not None:
        parts.append("carrier PWM" if int(pwm) == 1 else "average PWM")
    parts.append(f"{run.result.coupling} coupling")
    return "; ".join(parts)


def run_header(run: DriveRun) -> str:
    return f"{run_title(run)}\n  FMUs: {fmu_list(run)}"


def _window_times(run: DriveRun) -> tuple[np.ndarray, np.ndarray]:
    """The start and end times of the steps of the figures' window."""
    plant = run.signals_of("plant")
    assert plant is not None and run.window is not None
    rows = np.arange(run.window.start, run.window.stop)
    time = np.asarray(plant["time"])
    return time[np.maximum(rows - 1, 0)], time[rows]


def _period_means(run: DriveRun, values: np.ndarray) -> np.ndarray | None:
    """The mean of a per-step signal over each electrical period of the figures' window; None
    without a rotor angle (metrics.rotor_angle)."""
    plant = run.signals_of("plant")
    assert plant is not None and run.window is not None and run.geometry is not None
    period = run.geometry.electrical_period
    theta, _basis = rotor_angle(plant)
    if theta is None:
        return None
    rows = np.arange(run.window.start, run.window.stop)
    start_angle = theta[np.maximum(rows - 1, 0)]
    # the window starts on a period boundary, less than one step's angle before its first step
    first = math.floor(start_angle[0] / period + 1e-9) * period
    index = np.clip(np.floor((start_angle - first) / period + 1e-9).astype(int), 0, None)
    return np.array([values[index == k].mean() for k in np.unique(index)])


def steadiness(run: DriveRun) -> list[str]:
    """Why the figures' window is not steady (empty: it is). The rule, each reason on its own:
    the speed reference or the load changes inside the window (where it reaches the run), the
    speed loop's mean error exceeds max(SPEED_ERROR_SHARE of the reference, SPEED_ERROR_FLOOR_RPM),
    the free rotor's per-period mean speeds spread by more than that bound (of their mean), or
    T_ref's per-period means spread more than T_REF_DRIFT_SHARE of their mean."""
    f = run.figures
    if f is None or run.window is None:
        return []
    s = run.scenario
    starts, ends = _window_times(run)
    reasons = []
    if speed_profile_applied(run) and (change := s.speed.changes(starts, "rpm")):
        reasons.append(f"the speed reference changes inside it ({change})")
    if (load_torque_applied(run) or load_as_torque_reference(run)) and (change := s.load.changes(starts, "N.m")):
        what = "the load (and with it T_ref)" if load_as_torque_reference(run) else "the load"
        reasons.append(f"{what} changes inside it ({change})")
    speed_loop = held_speed(run) is False and control_mode(run) in ("speed", None)
    if speed_loop and run.speed_reference is not None and math.isfinite(f.speed_error):
        bound = max(SPEED_ERROR_SHARE * abs(rad_per_s_to_rpm(run.speed_reference)), SPEED_ERROR_FLOOR_RPM)
        if abs(f.speed_error) > bound:
            reasons.append(
                f"the mean speed error {f.speed_error:+.1f} rpm exceeds {bound:g} rpm "
                f"(1 % of the reference, at least {SPEED_ERROR_FLOOR_RPM:g} rpm)"
            )
    plant = run.signals_of("plant")
    means = _period_means(run, np.asarray(plant["omega"])[run.window]) if plant and "omega" in plant else None
    if held_speed(run) is False and means is not None:
        # also where no loop holds a speed (torque control, a controller of currents): a rotor
        # still speeding up or slowing down is no operating point
        speeds = rad_per_s_array_to_rpm(means)
        bound = max(SPEED_ERROR_SHARE * abs(float(np.mean(speeds))), SPEED_ERROR_FLOOR_RPM)
        if speeds.max() - speeds.min() > bound:
            reasons.append(
                f"the speed drifts: its means per electrical period span {speeds.min():.1f}..{speeds.max():.1f} rpm "
                f"(steady: within {bound:.1f} rpm)"
            )
    signals = run.signals_of("controller")
    means = _period_means(run, np.asarray(signals["T_ref"])[run.window]) if signals and "T_ref" in signals else None
    if means is not None:
        mean = float(np.mean(means))
        spread = float(means.max() - means.min())
        if abs(mean) > 1e-9 and spread > T_REF_DRIFT_SHARE * abs(mean):
            reasons.append(
                f"T_ref drifts: its means per electrical period span {means.min():.3f}..{means.max():.3f} N.m, "
                f"{spread / abs(mean) * 100:.1f} % of their mean (steady: within {T_REF_DRIFT_SHARE * 100:g} %)"
            )
    return reasons


def _last_change(run: DriveRun) -> float | None:
    """The last time the speed reference or the load steps, within the run."""
    s = run.scenario
    times = []
    for applied, profile in (
        (speed_profile_applied(run), s.speed),
        (load_torque_applied(run) or load_as_torque_reference(run), s.load),
    ):
        if applied and not profile.interpolate:
            times += [
                t for t, a, b in zip(profile.times[1:], profile.values, profile.values[1:]) if a != b and t < s.length
            ]
    return max(times) if times else None


def _figure(f: Figures, name: str, value: float, text: str) -> str:
    """ "K_pk 8.1 %", "K_pk 8.1 % (sampled)" or "K_pk n/a": one figure of the line."""
    if not math.isfinite(value):
        return f"{name} n/a"
    return f"{name} {text}" + (" (sampled)" if name in f.sampled else "")


def figures_line(f: Figures) -> str:
    """The figures of merit on one line; a sampled figure says so, an absent one is n/a (the run's
    notes say why)."""
    if math.isfinite(f.speed_error):
        speed_error = f"{f.speed_error:+.2f} rpm"
    else:
        speed_error = "n/a" if any(what == "speed error" for what, _ in f.absent) else "n/a (no speed reference)"
    span = f"{f.periods} electrical periods, " if f.basis != "time" else "no rotor angle: "
    return (
        f"{_figure(f, 'T_avg', f.T_avg, f'{f.T_avg:.3f} N.m')}  {_figure(f, 'K_pk', f.K_pk, f'{f.K_pk:.1f} %')}  "
        f"{_figure(f, 'K_rms', f.K_rms, f'{f.K_rms:.2f} %')}  {_figure(f, 'I_cu', f.I_cu, f'{f.I_cu:.4f} A')}  "
        f"{_figure(f, 'peak current', f.i_peak, f'{f.i_peak:.2f} A')}  speed error {speed_error}  "
        f"({span}{f.window * 1e3:.1f} ms)"
    )


def format_figures(run: DriveRun) -> str:
    """The header, then the figures of merit (or why there are none), switching and fallback, and
    whether the window was steady, with the --window hint when it was not."""
    lines = [run_header(run)]
    f = run.figures
    if f is None:
        lines.append(f"  {run.figures_note or 'figures of merit: none'}")
        return "\n".join(lines)
    lines.append(f"  {figures_line(f)}")
    starts, ends = _window_times(run)
    if run.window_asked is not None:
        t0, t1 = run.window_asked
        what = "its whole electrical periods" if f.basis != "time" else "its steps (no rotor angle)"
        lines.append(f"  over --window {t0:g}:{t1:g}: {what}, {starts[0]:.4f}..{ends[-1]:.4f} s")
    if run.switching_hz is not None:
        lines.append(f"  mean switching frequency {run.switching_hz / 1e3:.2f} kHz per phase")
    if run.fallback_share is not None and run.fallback_share > 0:
        lines.append(f"  speed-limit fallback to PWM-DITC in {run.fallback_share * 100:.1f} % of the periods")
    reasons = steadiness(run)
    if reasons:
        lines.append(f"  not steady over the window {starts[0]:.4f}..{ends[-1]:.4f} s: " + "; ".join(reasons))
        lines.append(_steady_hint(run))
    return "\n".join(lines)


HINT_GRID_S = 0.01  # the steady hint's T0 is looked for on this grid (what a user types)
HINT_PERIODS = 4  # and its window holds at least this many electrical periods


def steady_part(run: DriveRun) -> tuple[float, float] | None:
    """The earliest window [T0, stop] after the last change of speed or load (T0 on a 10 ms grid)
    whose figures are steady by the rule of `steadiness`, with at least HINT_PERIODS electrical
    periods at the final speed reference; None when the run has none (it is too short)."""
    if run.geometry is None:
        return None
    s = run.scenario
    stop, last = s.length, _last_change(run) or 0.0
    final_rpm = abs(float(s.speed.sample(np.array([stop]))[0])) or abs(s.speed.initial())
    shortest = HINT_PERIODS * run.geometry.period_time(max(final_rpm, 1.0))
    k = math.ceil(last / HINT_GRID_S - 1e-9)
    while (t0 := round(k * HINT_GRID_S, 6)) + shortest <= stop + 1e-12:
        if t0 > 0.0:
            try:
                candidate = summarize(s, run.result, run.geometry, setup=run.setup, window=(t0, stop))
            except WindowError:  # too few whole periods in it: so are the later ones
                return None
            if candidate.figures is not None and not steadiness(candidate):
                return t0, stop
        k += 1
    return None


def _steady_hint(run: DriveRun) -> str:
    """The --window that is steady by the same rule (computed, not guessed), or why there is none."""
    found = steady_part(run)
    if found is not None:
        return (
            f"  for figures of a steady part: --window {found[0]:g}:{found[1]:g} (the first window after the last "
            "change that is steady by the same rule: its whole electrical periods)"
        )
    after = _last_change(run)
    since = f" after the last change at {after:g} s" if after is not None else ""
    return (
        f"  no steady window of {HINT_PERIODS} electrical periods{since} in this run "
        f"(0..{run.scenario.length:g} s): run longer (--stop-time)"
    )
