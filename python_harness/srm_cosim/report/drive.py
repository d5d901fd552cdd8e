"""Figures of a drive run in the paper's style (its Figures 6 to 8), PNG, drawn on
matplotlib.figure.Figure (no pyplot: no backend is chosen for whoever imports this):
- the overview: the whole run, speed with its reference, torque with the reference torque as a
  trace, phase currents: what a speed step, a load profile or a start-up did;
- the steady-state detail over a window of whole electrical periods: phase currents, phase
  torques with their references, total torque with its per-step min..max band and the
  reference, duties, fluxes.
Every axis shows plain values (no offset labels), time in ms."""

from __future__ import annotations

from collections.abc import Callable, Mapping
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


# every panel's legend outside its axes, on the right, where it covers no data whatever the
# signals do (peaks at the top, duties at +-1, a torque dip at the bottom: there is no free corner
# that stays free); the figures are widened by the legends' column
OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0}
WIDTH_IN = 9.6


def _legend(ax: Axes, missing: str, **options: Any) -> None:
    """The panel's legend, outside the axes on the right; a panel with nothing to draw says what
    the FMUs did not give instead (no empty legend, no warning)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**{**OUTSIDE, **options})
    else:
        ax.text(0.5, 0.5, missing, transform=ax.transAxes, ha="center", va="center", color="0.4")


def _panel_currents(ax: Axes, plant: Signals, w: slice, t: np.ndarray) -> None:
    for k, name in enumerate(_phases(plant, "i")):
        ax.plot(t, np.asarray(plant[name])[w], color=PHASE_COLORS[k % 3], lw=0.8, label=name)
    ax.set_ylabel("phase current [A]")
    _legend(ax, "the plant has no phase currents i[1..3]")


def _panel_torque(ax: Axes, plant: Signals, controller: Signals | None, w: slice, t: np.ndarray) -> None:
    """T_e: the plant's step statistics (min..max band and step mean) where it has them, else
    its values at the communication points; with T_ref."""
    if "T_e_min" in plant and "T_e_max" in plant:
        ax.fill_between(
            t,
            np.asarray(plant["T_e_min"])[w],
            np.asarray(plant["T_e_max"])[w],
            color="0.75",
            step="pre",
            lw=0,
            label="T_e min..max per step",
        )
    if "T_e_mean" in plant:
        ax.plot(t, np.asarray(plant["T_e_mean"])[w], color="k", lw=0.9, drawstyle="steps-pre", label="T_e (step mean)")
    elif "T_e" in plant:
        ax.plot(t, np.asarray(plant["T_e"])[w], color="k", lw=0.9, label="T_e (sampled)")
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
    _legend(ax, "no torque: the plant has no T_e")
    if ax.get_legend_handles_labels()[0] and not any(name in plant for name in ("T_e", "T_e_mean")):
        ax.text(0.5, 0.9, "the plant has no T_e", transform=ax.transAxes, ha="center", va="top", color="0.4")


def overview_figure(
    plant: Signals,
    controller: Signals | None,
    *,
    title: str,
    speed_ref_rpm: np.ndarray | None = None,
    load: np.ndarray | None = None,
    window_s: tuple[float, float] | None = None,
) -> Figure:
    """The whole run: speed (with its reference), torque (with T_ref and the load), currents.
    speed_ref_rpm and load: per recorded point, when the scenario knows them; window_s: the span
    [s] the figures of merit were taken over, shaded on every panel."""
    # matplotlib (about half a second to import) only when a figure is drawn: a run with --no-plot,
    # or a command that draws nothing, does not pay for it
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(WIDTH_IN, 7), constrained_layout=True)
        axes = fig.subplots(3, 1, sharex=True)
        w = slice(None)
        t = _time_ms(plant, w)
        if "omega" in plant:
            axes[0].plot(t, rad_per_s_array_to_rpm(np.asarray(plant["omega"])), color="k", lw=0.9, label="speed")
        if speed_ref_rpm is not None:
            axes[0].plot(
                t, speed_ref_rpm, color="tab:red", ls="--", lw=0.8, drawstyle="steps-post", label="speed reference"
            )
        axes[0].set_ylabel("speed [rpm]")
        _legend(axes[0], "the plant has no omega")
        _panel_torque(axes[1], plant, controller, w, t)
        if load is not None:
            axes[1].plot(t, load, color="tab:purple", ls=":", lw=1.0, drawstyle="steps-post", label="load")
            axes[1].legend(**OUTSIDE)
        _panel_currents(axes[2], plant, w, t)
        if window_s is not None:
            for k, ax in enumerate(axes):
                label = "figures-of-merit window" if k == 0 else None
                ax.axvspan(window_s[0] * 1e3, window_s[1] * 1e3, color="tab:blue", alpha=0.08, lw=0, label=label)
            _legend(axes[0], "the plant has no omega")
        axes[2].set_xlabel("time [ms]")
        fig.suptitle(title, fontsize=9)
    return fig


def _panel_phase_torques(ax: Axes, plant: Signals, controller: Signals | None, w: slice, t: np.ndarray) -> None:
    for k, name in enumerate(_phases(plant, "T_phase")):
        ax.plot(t, np.asarray(plant[name])[w], color=PHASE_COLORS[k % 3], lw=0.8, label=name)
    for k, name in enumerate(_phases(controller or {}, "T_ref_phase")):
        assert controller is not None
        ax.plot(
            t,
            np.asarray(controller[name])[w],
            color=PHASE_COLORS[k % 3],
            ls="--",
            lw=0.7,
            drawstyle="steps-pre",
            label=name,
        )
    ax.set_ylabel("phase torque [N.m]")
    _legend(ax, "no phase torques")


def _panel_duties(ax: Axes, plant: Signals, controller: Signals | None, w: slice, t: np.ndarray) -> None:
    assert controller is not None
    for k, name in enumerate(_phases(controller, "duty")):
        ax.plot(
            t, np.asarray(controller[name])[w], color=PHASE_COLORS[k % 3], lw=0.8, drawstyle="steps-pre", label=name
        )
    ax.set_ylabel("duty command")
    ax.set_ylim(-1.1, 1.1)
    _legend(ax, "no duties")


def _panel_fluxes(ax: Axes, plant: Signals, controller: Signals | None, w: slice, t: np.ndarray) -> None:
    for k, name in enumerate(_phases(plant, "psi")):
        ax.plot(t, np.asarray(plant[name])[w], color=PHASE_COLORS[k % 3], lw=0.8, label=name)
    ax.set_ylabel("flux linkage [Wb]")
    _legend(ax, "no flux linkages")


def steady_figure(plant: Signals, controller: Signals | None, *, title: str, window: slice) -> Figure:
    """A window of the steady state: currents, phase torques with their references, total
    torque, duties, fluxes; a panel the FMUs have no signal for is left out (the currents and the
    torque panels say what is missing instead)."""
    # matplotlib (about half a second to import) only when a figure is drawn: a run with --no-plot,
    # or a command that draws nothing, does not pay for it
    import matplotlib
    from matplotlib.figure import Figure

    phase_torques = bool(_phases(plant, "T_phase") or _phases(controller or {}, "T_ref_phase"))
    panels = [
        lambda ax, w, t: _panel_currents(ax, plant, w, t),
        *([_curry(_panel_phase_torques, plant, controller)] if phase_torques else []),
        lambda ax, w, t: _panel_torque(ax, plant, controller, w, t),
        *([_curry(_panel_duties, plant, controller)] if controller is not None and _phases(controller, "duty") else []),
        *([_curry(_panel_fluxes, plant, controller)] if _phases(plant, "psi") else []),
    ]
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(WIDTH_IN, 2.0 * len(panels) + 0.6), constrained_layout=True)
        axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
        t = _time_ms(plant, window)
        for ax, panel in zip(axes, panels):
            panel(ax, window, t)
        axes[-1].set_xlabel("time [ms]")
        fig.suptitle(title, fontsize=9)
    return fig


def _curry(panel: Callable[..., None], plant: Signals, controller: Signals | None) -> Callable[..., None]:
    return lambda ax, w, t: panel(ax, plant, controller, w, t)


def plot_overview(
    path: str | Path,
    plant: Signals,
    controller: Signals | None,
    *,
    title: str,
    speed_ref_rpm: np.ndarray | None = None,
    load: np.ndarray | None = None,
    window_s: tuple[float, float] | None = None,
) -> Path:
    figure = overview_figure(plant, controller, title=title, speed_ref_rpm=speed_ref_rpm, load=load, window_s=window_s)
    return _finish(figure, path)


def plot_steady(path: str | Path, plant: Signals, controller: Signals | None, *, title: str, window: slice) -> Path:
    return _finish(steady_figure(plant, controller, title=title, window=window), path)


def plot_drive(signals: Signals, path: str | Path, *, title: str, window: slice | None = None) -> Path:
    """The steady detail of a plant run with no controller FMU (the plant demo)."""
    return plot_steady(path, signals, None, title=title, window=window or slice(None))
