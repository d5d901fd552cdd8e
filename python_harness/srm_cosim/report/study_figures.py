"""The figures of the paper study (docs/study.md), drawn from its StudyResult (paper.study_run):
I_cu and K_pk against theta_on per speed, DPTC's gain against speed and against U_dc, and the
figures in the paper's style (phase torques, one commutation, the start-up and brake step, copper
loss, efficiency and switching). Each figure's file name is FILES' (the report links them)."""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from srm_cosim.paper.nonideal import EFFECTS
from srm_cosim.paper.study import DEG, VARIANTS
from srm_cosim.paper.study_run import MISMATCH_VARIANTS, PROTOCOL_VARIANTS, SWEEP_VARIANTS, PaperRuns, StudyResult
from srm_cosim.paper.table import PAPER_K_PK

DPI = 100
PALETTE = 128  # colours of the written PNGs: a palette image is a quarter of the RGBA one (docs/img/)
COLORS = {"PWM-DITC": "tab:blue", "DPTC": "tab:red", "DPTC-sym": "tab:green"}
PHASE_COLORS = ("tab:blue", "tab:orange", "tab:green")
GAIN_STYLES = (("on", "o-"), ("off", "s--"), ("boundary", "^:"), ("sym-on", "x-"), ("sym-off", "d--"))
PAPER_GAIN = ([200, 400, 800], [8.96, 7.80, 6.25])  # the paper's DPTC gain over PWM-DITC [%]


def theta_on_file(speed: float) -> str:
    return f"theta_on_{speed:g}rpm.png"


GAIN_SPEED_FILE = "gain_vs_speed.png"
GAIN_UDC_FILE = "gain_vs_udc.png"
PHASE_TORQUE_FILE = "paper_phase_torque_200rpm.png"
COMMUTATION_FILE = "paper_commutation_400rpm.png"
STEPS_FILE = "paper_steps.png"
ENERGY_FILE = "paper_energy_switching.png"
BENCH_SIZES_FILE = "bench_effect_sizes.png"


def theta_on_figure(res: StudyResult, speed: float) -> Figure:
    fig = Figure(figsize=(11, 3.6), constrained_layout=True)
    a1, a2 = fig.subplots(1, 2)
    for v in SWEEP_VARIANTS:
        rows = sorted(
            (r for r in res.sweep if r["variant"] == v and r["speed_rpm"] == speed), key=lambda r: r["theta_on"]
        )
        th = [r["theta_on"] / DEG for r in rows]
        label = v if v != "DPTC" else "DPTC (spec)"
        a1.plot(th, [r["I_cu"] for r in rows], "o-", ms=3, color=COLORS[v], label=label)
        a2.plot(th, [r["K_pk"] for r in rows], "o-", ms=3, color=COLORS[v], label=v)
    a1.axhline(res.bounds[speed]["I_cu"], color="k", ls="--", lw=0.8, label="bound, constant torque")
    a1.axhline(res.bounds_mean[speed]["I_cu"], color="0.5", ls=":", lw=0.8, label="bound, mean torque")
    a1.set_xlabel("theta_on [deg]")
    a1.set_ylabel("I_cu [A]")
    a2.set_xlabel("theta_on [deg]")
    a2.set_ylabel("K_pk [%]")
    a1.legend(fontsize=7)
    fig.suptitle(f"{speed:g} rpm, {res.config.load:g} N.m: copper-loss index and peak ripple against the turn-on angle")
    return fig


def _gain(row: dict, label: str) -> float:
    return 100 * (row["PWM-DITC"] - row[label]) / row["PWM-DITC"]


def gain_speed_figure(res: StudyResult) -> Figure:
    fig = Figure(figsize=(11, 3.6), constrained_layout=True)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, theta_on in zip(axes, (0.0, 2.0)):
        rows = [r for r in res.gain_speed if r["theta_on_deg"] == theta_on]
        sp = [r["speed_rpm"] for r in rows]
        for label, style in GAIN_STYLES:
            ax.plot(sp, [_gain(r, label) for r in rows], style, ms=4, label=f"DPTC {label}")
        ax.plot(*PAPER_GAIN, "k*", ms=8, label="paper")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("speed [rpm]")
        ax.set_title(f"theta_on = {theta_on:g} deg")
    axes[0].set_ylabel("I_cu gain over PWM-DITC [%]")
    axes[0].legend(fontsize=7)
    return fig


def gain_udc_figure(res: StudyResult) -> Figure:
    fig = Figure(figsize=(6, 3.6), constrained_layout=True)
    ax = fig.subplots()
    for s in sorted({r["speed_rpm"] for r in res.gain_udc}):
        rows = [r for r in res.gain_udc if r["speed_rpm"] == s]
        for label, style in (("on", "o-"), ("off", "s--")):
            ax.plot(
                [r["U_dc"] for r in rows],
                [_gain(r, label) for r in rows],
                style,
                ms=4,
                label=f"{s:g} rpm, switch {label}",
            )
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("U_dc [V]")
    ax.set_ylabel("I_cu gain over PWM-DITC [%]")
    ax.set_title("theta_on = 0: gain against the voltage margin")
    ax.legend(fontsize=7)
    return fig


def phase_torque_figure(runs: PaperRuns) -> Figure:
    """Phase torques with their references and the total, and the phase currents, per variant."""
    fig = Figure(figsize=(12, 7.5), constrained_layout=True)
    axes = fig.subplots(3, 2, sharex=True)
    for row, (v, run) in enumerate(runs.phase_torque.items()):
        plant, ctrl = run.signals_of("plant"), run.signals_of("controller")
        assert plant is not None and ctrl is not None and run.window is not None
        w = slice(run.window.start, run.window.start + int(2 * 0.0375 / 1e-4))
        t = (plant["time"][w] - plant["time"][w][0]) * 1e3
        for p, c in zip((1, 2, 3), PHASE_COLORS):
            axes[row, 0].plot(t, plant[f"T_phase[{p}]"][w], color=c, lw=0.9)
            # the reference is planned for two periods ahead: shift it onto the instant it is for
            axes[row, 0].plot(t[2:], ctrl[f"T_ref_phase[{p}]"][w][:-2], color=c, lw=0.7, ls="--")
            axes[row, 1].plot(t, plant[f"i[{p}]"][w], color=c, lw=0.9)
        axes[row, 0].plot(t, plant["T_e"][w], "k", lw=0.8)
        axes[row, 0].set_ylabel(f"{v}\nT [N.m]")
        axes[row, 1].set_ylabel("i [A]")
    axes[-1, 0].set_xlabel("time [ms]")
    axes[-1, 1].set_xlabel("time [ms]")
    fig.suptitle(
        "200 rpm, 5 N.m, theta_on 2 deg: phase torque (solid) and its reference (dashed), total torque "
        "(black); phase currents"
    )
    return fig


def commutation_figure(runs: PaperRuns) -> Figure:
    """One commutation in detail, DPTC (spec) at 400 rpm: allocations, index, omega_lim, strategy."""
    run = runs.commutation
    plant, ctrl = run.signals_of("plant"), run.signals_of("controller")
    assert plant is not None and ctrl is not None and run.window is not None
    n = int(0.01875 / 1e-4)  # one stroke at 400 rpm
    w = slice(run.window.start, run.window.start + n)
    t = (plant["time"][w] - plant["time"][w][0]) * 1e3
    fig = Figure(figsize=(9, 8), constrained_layout=True)
    axes = fig.subplots(4, 1, sharex=True)
    for p in (1, 2, 3):
        axes[0].plot(t, ctrl[f"T_ref_phase[{p}]"][w], lw=0.9, label=f"T_ref_phase[{p}]")
        axes[0].plot(t, plant[f"T_phase[{p}]"][w], lw=0.6, ls=":")
    axes[0].plot(t, ctrl["T_ref"][w], "k--", lw=0.7, label="T_ref")
    axes[0].set_ylabel("allocation [N.m]")
    axes[0].legend(fontsize=7, ncol=4)
    axes[1].step(t, ctrl["alloc_index"][w], where="post")
    axes[1].set_ylabel("chosen j\n(-1: none)")
    axes[2].plot(t, np.minimum(ctrl["omega_lim"][w], 200.0) * 30 / math.pi, label="omega_lim (capped)")
    axes[2].plot(t, plant["omega"][w] * 30 / math.pi, label="speed")
    axes[2].set_ylabel("rpm")
    axes[2].legend(fontsize=7)
    axes[3].step(t, ctrl["strategy"][w], where="post")
    axes[3].set_ylabel("strategy\n(3 fallback, 4 DPTC)")
    axes[3].set_xlabel("time [ms]")
    fig.suptitle("DPTC (spec reading), 400 rpm, one stroke: allocations, chosen candidate, speed limit and strategy")
    return fig


def steps_figure(runs: PaperRuns) -> Figure:
    """Speed and load steps with the brake: start-up from rest to 400 rpm, then the brake 5 -> 8 N.m."""
    fig = Figure(figsize=(9, 6), constrained_layout=True)
    axes = fig.subplots(2, 1, sharex=True)
    for v, r in runs.steps.items():
        plant, ctrl = r.signals_of("plant"), r.signals_of("controller")
        assert plant is not None and ctrl is not None
        axes[0].plot(plant["time"], plant["omega"] * 30 / math.pi, lw=0.9, label=v)
        axes[1].plot(plant["time"], plant["T_e_mean"], lw=0.6, label=f"{v} T_e")
    axes[0].axhline(400, color="k", lw=0.5, ls="--")
    axes[0].set_ylabel("speed [rpm]")
    axes[0].legend(fontsize=7)
    axes[1].set_ylabel("T_e step mean [N.m]")
    axes[1].set_xlabel("time [s]")
    fig.suptitle("Start-up from rest against a 5 N.m brake (load_mode 1) to 400 rpm, brake 5 -> 8 N.m at 0.6 s")
    return fig


def energy_figure(res: StudyResult) -> Figure:
    """Copper loss, efficiency and switching per method (the paper protocol's rows)."""
    variants = [v for v in PROTOCOL_VARIANTS if any(r["variant"] == v for r in res.protocol)]
    fig = Figure(figsize=(13, 3.6), constrained_layout=True)
    axes = fig.subplots(1, 3)
    width = 0.8 / len(variants)
    for k, v in enumerate(variants):
        rows = [r for r in res.protocol if r["variant"] == v]
        x = np.arange(len(rows)) + k * width
        axes[0].bar(x, [r["P_cu_W"] for r in rows], width, label=v)
        axes[1].bar(x, [100 * r["efficiency"] for r in rows], width)
        axes[2].bar(x, [r["switching_per_s"] / 1e3 for r in rows], width)
    for ax, label in zip(axes, ("copper loss [W]", "E_mech/E_in [%]", "switching events [1e3/s]")):
        ax.set_xticks(np.arange(len(res.plan.speeds)) + 0.4 - width / 2)
        ax.set_xticklabels([f"{s:g} rpm" for s in res.plan.speeds])
        ax.set_ylabel(label)
    axes[1].set_ylim(60, 90)
    axes[0].legend(fontsize=7)
    fig.suptitle("Paper protocol (theta_on = 0): copper loss, efficiency and switching counts per method")
    return fig


def bench_sizes_figure(res: StudyResult) -> Figure:
    """K_pk against each bench effect's size (paper.nonideal), one panel per method, at the plan's
    bench speed; the ideal drive, the whole bench preset and the paper's value for reference."""
    speed = res.plan.bench_speed
    fig = Figure(figsize=(12, 7.2), constrained_layout=True)
    axes = fig.subplots(2, 2, sharex=True).ravel()
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:cyan"]
    for ax, v in zip(axes, MISMATCH_VARIANTS):
        for effect, color in zip(EFFECTS, colors):
            rows = sorted(
                (r for r in res.bench_sizes if r["variant"] == v and r["case"] == effect.label),
                key=lambda r: r["factor"],
            )
            ax.plot([r["factor"] for r in rows], [r["K_pk"] for r in rows], "o-", ms=3, color=color, label=effect.size)
        ideal = [r for r in res.bench if r["variant"] == v and r["case"] == "ideal" and r["speed_rpm"] == speed]
        bench = [r for r in res.bench if r["variant"] == v and r["case"] == "bench" and r["speed_rpm"] == speed]
        if ideal:
            ax.axhline(ideal[0]["K_pk"], color="k", lw=0.9, ls="--", label="ideal drive")
        if bench:
            ax.axhline(bench[0]["K_pk"], color="k", lw=1.5, ls="-", label="the whole bench preset")
        paper = PAPER_K_PK.get(VARIANTS[v][0], {}).get(int(speed))
        if paper is not None:
            ax.axhline(paper, color="0.45", lw=4, alpha=0.35, label="the paper's value at this speed")
        ax.set_xscale("log", base=2)
        ax.set_xticks(list(res.plan.bench_sizes))
        ax.set_xticklabels([f"{f:g}" for f in res.plan.bench_sizes])
        ax.set_title(v, fontsize=10)
        ax.set_ylabel("K_pk [%]")
        ax.grid(alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("effect size [x its bench value]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle(
        f"Peak torque ripple against the size of each bench effect alone, {speed:g} rpm, {res.config.load:g} N.m"
    )
    return fig


def figures_of(res: StudyResult) -> list[tuple[str, Callable[[], Figure]]]:
    """(file name, drawing) of every figure this result has, in the report's order."""
    out: list[tuple[str, Callable[[], Figure]]] = [
        (theta_on_file(s), partial(theta_on_figure, res, s)) for s in res.plan.speeds
    ]
    if res.gain_speed:
        out.append((GAIN_SPEED_FILE, lambda: gain_speed_figure(res)))
    if res.gain_udc:
        out.append((GAIN_UDC_FILE, lambda: gain_udc_figure(res)))
    if res.bench_sizes:
        out.append((BENCH_SIZES_FILE, lambda: bench_sizes_figure(res)))
    runs = res.paper_runs
    if runs is not None:
        out += [
            (PHASE_TORQUE_FILE, lambda: phase_torque_figure(runs)),
            (COMMUTATION_FILE, lambda: commutation_figure(runs)),
            (STEPS_FILE, lambda: steps_figure(runs)),
        ]
        if res.protocol:
            out.append((ENERGY_FILE, lambda: energy_figure(res)))
    return out


def save_png(fig: Figure, path: Path, dpi: float = DPI) -> Path:
    """The figure as a small PNG: rendered at `dpi`, then reduced to a palette of PALETTE colours
    (no dithering: the lines stay clean), without matplotlib's metadata, so the committed files
    change only when a figure does."""
    rendered = io.BytesIO()
    fig.savefig(rendered, format="png", dpi=dpi)
    image = Image.open(rendered).convert("RGB")
    image.quantize(colors=PALETTE, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
        path, format="png", optimize=True
    )
    return path


def write_figures(res: StudyResult, folder: Path, dpi: float = DPI) -> list[Path]:
    """Every figure of the study's result in `folder` (the report links them there)."""
    folder.mkdir(parents=True, exist_ok=True)
    return [save_png(draw(), folder / name, dpi) for name, draw in figures_of(res)]
