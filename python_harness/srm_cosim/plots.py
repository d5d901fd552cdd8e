"""Figures in the paper's style (its Figures 6 to 8): phase currents, per-phase and total
torque, and speed, over a short window of the steady state. Headless (Agg), PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .units import rad_per_s_array_to_rpm  # noqa: E402


def plot_drive(
    signals: dict[str, np.ndarray],
    path: str | Path,
    *,
    title: str,
    window: slice | None = None,
    T_ref: float | None = None,
) -> Path:
    """Three panels sharing the time axis (ms): currents, torques, speed (rpm)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    w = window or slice(None)
    t = (np.asarray(signals["time"])[w]) * 1e3
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True, constrained_layout=True)
    colors = ["tab:blue", "tab:orange", "tab:green"]
    for p in (1, 2, 3):
        axes[0].plot(t, np.asarray(signals[f"i[{p}]"])[w], color=colors[p - 1], label=f"i{p}")
        if f"T_phase[{p}]" in signals:
            axes[1].plot(t, np.asarray(signals[f"T_phase[{p}]"])[w], color=colors[p - 1], lw=0.8, label=f"T{p}")
    axes[0].set_ylabel("phase current [A]")
    axes[0].legend(loc="upper right", ncols=3)
    T_mean = np.asarray(signals["T_e_mean"])[w]
    axes[1].fill_between(
        t,
        np.asarray(signals["T_e_min"])[w],
        np.asarray(signals["T_e_max"])[w],
        color="0.7",
        step="pre",
        label="T_e min..max per step",
    )
    axes[1].plot(t, T_mean, color="k", lw=1.0, drawstyle="steps-pre", label="T_e (step mean)")
    if T_ref is not None:
        axes[1].axhline(T_ref, color="tab:red", ls="--", lw=0.8, label="T_ref")
    axes[1].set_ylabel("torque [N.m]")
    axes[1].legend(loc="lower right", ncols=4, fontsize=7, framealpha=0.9)
    axes[2].plot(t, rad_per_s_array_to_rpm(np.asarray(signals["omega"])[w]), color="k")
    axes[2].set_ylabel("speed [rpm]")
    axes[2].set_xlabel("time [ms]")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
