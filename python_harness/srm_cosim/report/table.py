"""The figures of the paper's table (`srm-cosim table`): one per speed, comparison_<speed>rpm.png,
the methods one under the other: phase currents, and the torque's per-step min..max band, its
mean and the reference, on one torque scale for all methods."""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib.figure import Figure

from srm_cosim.drive.metrics import steady_window
from srm_cosim.drive.operating_point import LOAD
from srm_cosim.drive.run import DriveRun
from srm_cosim.drive.scenario import METHOD_NAMES
from srm_cosim.machine.geometry import plot_window
from srm_cosim.paper.table import electrical_period, plant_signals

Runs = dict[tuple[int, float], DriveRun]


def figure_name(speed: float) -> str:
    return f"comparison_{speed:g}rpm.png"


def speed_figure(runs: Runs, speed: float) -> Figure:
    methods = sorted(m for (m, s) in runs if s == speed)
    fig = Figure(figsize=(11, 2.3 * len(methods)), constrained_layout=True)
    axes = fig.subplots(len(methods), 2, sharex="col", squeeze=False)
    limits = [math.inf, -math.inf]
    for row, method in enumerate(methods):
        run = runs[(method, speed)]
        sig = plant_signals(run)
        period = electrical_period(run)
        window = plot_window(sig["theta"], steady_window(sig["theta"], period), period)
        t = (sig["time"][window] - sig["time"][window][0]) * 1e3
        for p in (1, 2, 3):
            axes[row, 0].plot(t, sig[f"i[{p}]"][window], lw=0.9)
        axes[row, 0].set_ylabel(f"{METHOD_NAMES[method]}\ni [A]")
        axes[row, 1].fill_between(t, sig["T_e_min"][window], sig["T_e_max"][window], color="0.75", step="pre")
        axes[row, 1].plot(t, sig["T_e_mean"][window], color="k", lw=0.8, drawstyle="steps-pre")
        controller = run.signals_of("controller")
        if controller is None:
            raise ValueError("the table's run recorded no controller signals")
        axes[row, 1].plot(t, controller["T_ref"][window], color="tab:red", ls="--", lw=0.7)
        axes[row, 1].set_ylabel("T_e [N.m]")
        limits = [min(limits[0], sig["T_e_min"][window].min()), max(limits[1], sig["T_e_max"][window].max())]
    for row in range(len(methods)):  # one torque scale for all methods, so ripples compare by eye
        axes[row, 1].set_ylim(limits[0] - 0.1, limits[1] + 0.1)
    axes[-1, 0].set_xlabel("time [ms]")
    axes[-1, 1].set_xlabel("time [ms]")
    fig.suptitle(
        f"{speed:g} rpm, {LOAD:g} N.m load: phase currents; torque min..max (grey) and mean (black) "
        f"per 100 us step, T_ref dashed"
    )
    return fig


def plot_speed(runs: Runs, speed: float, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    speed_figure(runs, speed).savefig(path, dpi=100)
    return path


def plot_speeds(runs: Runs, output: Path) -> list[Path]:
    """One figure per speed of the runs, in `output`."""
    return [plot_speed(runs, s, output / figure_name(s)) for s in sorted({s for _, s in runs})]
