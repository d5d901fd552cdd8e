"""A drive run's figures written to a folder: the overview of the whole run, the steady detail, or both."""

from __future__ import annotations

import textwrap
from pathlib import Path

from srm_cosim.drive.metrics import rotor_angle, steady_window
from srm_cosim.drive.run import DriveRun
from srm_cosim.drive.scenario import Scenario
from srm_cosim.drive.summary import load_torque_applied, run_title, speed_profile_applied
from srm_cosim.errors import UserError
from srm_cosim.machine.geometry import plot_window
from srm_cosim.report.drive import plot_overview, plot_steady

PLOT_KINDS = ("overview", "steady", "both")


def _steady_plot_window(run: DriveRun) -> slice:
    """Two electrical periods of the figures' window (metrics.rotor_angle: theta, else the
    integral of omega); the whole figures' window without a rotor angle, the whole run without
    either."""
    plant = run.signals_of("plant")
    angle, _basis = rotor_angle(plant) if plant is not None else (None, "time")
    if run.geometry is None or angle is None:
        return run.window if run.window is not None and angle is None else slice(None)
    period = run.geometry.electrical_period
    try:
        figures_window = run.window if run.window is not None else steady_window(angle, period)
        return plot_window(angle, figures_window, period)
    except ValueError:
        return slice(None)  # too short for a steady window: the whole run


def _figures_span(run: DriveRun) -> tuple[float, float] | None:
    """[s] the figures of merit cover: from the start of the window's first step to its last point."""
    plant = run.signals_of("plant")
    if run.window is None or run.figures is None or plant is None:
        return None
    time = plant["time"]
    first, last = run.window.start or 0, (run.window.stop or len(time)) - 1
    return float(time[max(first - 1, 0)]), float(time[last])


PLOT_FILES = {"overview": "drive_overview.png", "steady": "drive.png"}


def default_plot(scenario: Scenario) -> str:
    """The steady detail for a constant operating point, the overview when something changes."""
    return "steady" if scenario.speed.is_constant and scenario.load.is_constant else "overview"


def plot_run(run: DriveRun, folder: Path, kind: str | None = None) -> list[Path]:
    """The run's figures in `folder` (PLOT_FILES): the overview of the whole run, the steady
    detail over two electrical periods of its figures-of-merit window, or both (kind None: the
    default for the scenario). Nothing when the run recorded no plant signals."""

    plant = run.signals_of("plant")
    if plant is None:
        return []
    kind = kind or default_plot(run.scenario)
    if kind not in PLOT_KINDS:
        raise UserError(f"--plot: expected one of {', '.join(PLOT_KINDS)}, got '{kind}'")
    controller = run.signals_of("controller")
    title = textwrap.fill(run_title(run), 110)  # the figures are 9.6 in wide: a long header in lines
    written = []
    if kind in ("overview", "both"):
        s = run.scenario
        load = s.load.sample(plant["time"]) if load_torque_applied(run) else None
        written.append(
            plot_overview(
                folder / PLOT_FILES["overview"],
                plant,
                controller,
                title=title,
                speed_ref_rpm=s.speed.sample(plant["time"]) if speed_profile_applied(run) else None,
                load=load,
                window_s=_figures_span(run),
            )
        )
    if kind in ("steady", "both"):
        window = _steady_plot_window(run)
        written.append(plot_steady(folder / PLOT_FILES["steady"], plant, controller, title=title, window=window))
    return written
