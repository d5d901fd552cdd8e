"""Figures of a drive run in the paper's style (its Figures 6 to 8), PNG, drawn on
matplotlib.figure.Figure (no pyplot: no backend is chosen for whoever imports this):
- the overview: the whole run, speed with its reference, torque with the reference torque as a
  trace, phase currents: what a speed step, a load profile or a start-up did;
- the steady-state detail over a window of whole electrical periods: phase currents, phase
  torques with their references, total torque with its per-step min..max band and the
  reference, duties, fluxes.
Every axis shows plain values (no offset labels), time in ms."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from srm_cosim.machine.speed import rad_per_s_array_to_rpm

if TYPE_CHECKING:  # the annotations only; the figures import matplotlib when they are drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Signals = Mapping[str, np.ndarray]
PHASE_COLORS = ("tab:blue", "tab:orange", "tab:green")
STYLE: Any = {  # matplotlib rc keys (Any: its stubs type them as literals)
    "axes.formatter.useoffset": False,
    "font.size": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.fontsize": 7,
    "legend.framealpha": 0.9,
}


def _phases(signals: Signals, prefix: str) -> list[str]:
    return [n for n in (f"{prefix}[{p}]" for p in range(1, 10)) if n in signals]


def _time_ms(signals: Signals, window: slice) -> np.ndarray:
    return np.asarray(signals["time"])[window] * 1e3


def _finish(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def _panel_currents(ax: Axes, plant: Signals, w: slice, t: np.ndarray) -> None:
    for k, name in enumerate(_phases(plant, "i")):
        ax.plot(t, np.asarray(plant[name])[w], color=PHASE_COLORS[k % 3], lw=0.8, label=name)
    ax.set_ylabel("phase current [A]")
    ax.legend(loc="upper right", ncols=3)


def _panel_torque(ax: Axes, plant: Signals, controller: Signals | None, w: slice, t: np.ndarray) -> None:
    ax.fill_between(
        t,
        np.asarray(plant["T_e_min"])[w],
        np.asarray(plant["T_e_max"])[w],
        color="0.75",
        step="pre",
        lw=0,
        label="T_e min..max per step",
    )
    ax.plot(t, np.asarray(plant["T_e_mean"])[w], color="k", lw=0.9, drawstyle="steps-pre", label="T_e (step mean)")
    if controller is not None and "T_ref" in controller:
        ax.plot(
            t,
            np.asarray(controller["T_ref"])[w],
            color="tab:red",
            ls="--",
            lw=0.8,
            drawstyle="steps-pre",
            label="T_ref",
        )
    ax.set_ylabel("torque [N.m]")
    ax.legend(loc="lower right", ncols=3)


def overview_figure(
    plant: Signals,
    controller: Signals | None,
    *,
    title: str,
    speed_ref_rpm: np.ndarray | None = None,
    load: np.ndarray | None = None,
) -> Figure:
    """The whole run: speed (with its reference), torque (with T_ref and the load), currents.
    speed_ref_rpm and load: per recorded point, when the scenario knows them."""
    # matplotlib (about half a second to import) only when a figure is drawn: a run with --no-plot,
    # or a command that draws nothing, does not pay for it
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(8, 7), constrained_layout=True)
        axes = fig.subplots(3, 1, sharex=True)
        w = slice(None)
        t = _time_ms(plant, w)
        axes[0].plot(t, rad_per_s_array_to_rpm(np.asarray(plant["omega"])), color="k", lw=0.9, label="speed")
        if speed_ref_rpm is not None:
            axes[0].plot(
                t, speed_ref_rpm, color="tab:red", ls="--", lw=0.8, drawstyle="steps-post", label="speed reference"
            )
        axes[0].set_ylabel("speed [rpm]")
        axes[0].legend(loc="lower right")
        _panel_torque(axes[1], plant, controller, w, t)
        if load is not None:
            axes[1].plot(t, load, color="tab:purple", ls=":", lw=1.0, drawstyle="steps-post", label="load")
            axes[1].legend(loc="lower right", ncols=4)
        _panel_currents(axes[2], plant, w, t)
        axes[2].set_xlabel("time [ms]")
        fig.suptitle(title, fontsize=9)
    return fig


def steady_figure(plant: Signals, controller: Signals | None, *, title: str, window: slice) -> Figure:
    """A window of the steady state: currents, phase torques with their references, total
    torque, duties, fluxes."""
    # matplotlib (about half a second to import) only when a figure is drawn: a run with --no-plot,
    # or a command that draws nothing, does not pay for it
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(STYLE):
        panels = 5 if controller is not None and _phases(controller, "duty") else 4
        fig = Figure(figsize=(8, 2.0 * panels + 0.6), constrained_layout=True)
        axes = fig.subplots(panels, 1, sharex=True)
        t = _time_ms(plant, window)
        _panel_currents(axes[0], plant, window, t)
        for k, name in enumerate(_phases(plant, "T_phase")):
            axes[1].plot(t, np.asarray(plant[name])[window], color=PHASE_COLORS[k % 3], lw=0.8, label=name)
            reference = f"T_ref_phase[{k + 1}]"
            if controller is not None and reference in controller:
                axes[1].plot(
                    t,
                    np.asarray(controller[reference])[window],
                    color=PHASE_COLORS[k % 3],
                    ls="--",
                    lw=0.7,
                    drawstyle="steps-pre",
                    label=reference,
                )
        axes[1].set_ylabel("phase torque [N.m]")
        axes[1].legend(loc="upper right", ncols=3)
        _panel_torque(axes[2], plant, controller, window, t)
        if panels == 5 and controller is not None:
            for k, name in enumerate(_phases(controller, "duty")):
                axes[3].plot(
                    t,
                    np.asarray(controller[name])[window],
                    color=PHASE_COLORS[k % 3],
                    lw=0.8,
                    drawstyle="steps-pre",
                    label=name,
                )
            axes[3].set_ylabel("duty command")
            axes[3].set_ylim(-1.1, 1.1)
            axes[3].legend(loc="upper right", ncols=3)
        for k, name in enumerate(_phases(plant, "psi")):
            axes[-1].plot(t, np.asarray(plant[name])[window], color=PHASE_COLORS[k % 3], lw=0.8, label=name)
        axes[-1].set_ylabel("flux linkage [Wb]")
        axes[-1].legend(loc="upper right", ncols=3)
        axes[-1].set_xlabel("time [ms]")
        fig.suptitle(title, fontsize=9)
    return fig


def plot_overview(
    path: str | Path,
    plant: Signals,
    controller: Signals | None,
    *,
    title: str,
    speed_ref_rpm: np.ndarray | None = None,
    load: np.ndarray | None = None,
) -> Path:
    return _finish(overview_figure(plant, controller, title=title, speed_ref_rpm=speed_ref_rpm, load=load), path)


def plot_steady(path: str | Path, plant: Signals, controller: Signals | None, *, title: str, window: slice) -> Path:
    return _finish(steady_figure(plant, controller, title=title, window=window), path)


def plot_drive(signals: Signals, path: str | Path, *, title: str, window: slice | None = None) -> Path:
    """The steady detail of a plant run with no controller FMU (the plant demo)."""
    return plot_steady(path, signals, None, title=title, window=window or slice(None))
