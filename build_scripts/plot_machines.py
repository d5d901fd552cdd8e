#!/usr/bin/env python3
"""The figures and key figures of docs/machine-fea.md: the FEA machine next to the analytic one.

    python build_scripts/plot_machines.py [--fea FILE] [--analytic FILE] [--output docs/img]

reads two machine-data files (default: the committed FEA file and the plant FMU's analytic one)
and writes machine_fea_psi_T.png (psi(x, i) and T(x, i) of both) and machine_fea_torque_per_amp.png,
and prints the inductances, the saturation knee and the torque per ampere it reads off the tables.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python_harness"))
from srm_cosim.machine import data as machine_data  # noqa: E402
from srm_cosim.machine.data import lookup  # noqa: E402

FEA = ROOT / "python_harness" / "srm_cosim" / "machine" / "fea" / "fea_12_8.txt"


def analytic_file() -> Path:
    from srm_cosim.drive.scenario import DEFAULT_PLANT
    from srm_cosim.fmi.fmu import unpacked

    return Path(unpacked(DEFAULT_PLANT)) / "resources" / "machine_data.txt"


def key_figures(md: machine_data.MachineData) -> dict[str, float]:
    """Inductances at 0.25 A, the knee (where the aligned incremental inductance has fallen to
    half its unsaturated value) and the stroke-mean torque of a flat current."""
    S = md.half_pitch
    small = 0.25
    aligned = lookup(md, "psi_xi", S, md.i)
    incremental = np.gradient(aligned, md.i)
    knee = float(md.i[np.argmax(incremental < 0.5 * incremental[1])])
    stroke = md.stroke
    out = {
        "L_aligned_mH": 1e3 * lookup(md, "psi_xi", S, small) / small,
        "L_unaligned_mH": 1e3 * lookup(md, "psi_xi", 0.0, small) / small,
        "knee_A": knee,
        "psi_aligned_5A": float(lookup(md, "psi_xi", S, 5.0)),
        "psi_unaligned_5A": float(lookup(md, "psi_xi", 0.0, 5.0)),
    }
    for i in (2.0, 5.0, 10.0):
        dW = lookup(md, "Wc_xi", S, i) - lookup(md, "Wc_xi", 0.0, i)
        out[f"mean_T_{i:g}A"] = float(dW / stroke)  # the 3 phases' stroke-mean torque at a flat current
        out[f"peak_T_{i:g}A"] = float(lookup(md, "T_xi", md.x, i).max())
    return out


def plot(fea: machine_data.MachineData, analytic: machine_data.MachineData, output: Path) -> list[Path]:
    output.mkdir(parents=True, exist_ok=True)
    currents = (1.0, 2.0, 3.0, 5.0, 7.5, 10.0, 15.0)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True, sharex="row")
    for col, (md, label) in enumerate(((analytic, "analytic (machine-model.md)"), (fea, "FEA fea_12_8"))):
        x_deg = np.degrees(md.x)
        positions = np.radians([0.0, 5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0, 22.5])
        for x in positions:
            axes[0, col].plot(md.i, lookup(md, "psi_xi", x, md.i), lw=1.0, label=f"{np.degrees(x):g} deg")
        axes[0, col].set_title(f"{label}: psi(x, i)")
        axes[0, col].set_xlabel("i [A]")
        axes[0, col].set_ylabel("psi [Wb]")
        axes[0, col].set_xlim(0, 20)
        axes[0, col].set_ylim(0, 1.0)
        axes[0, col].grid(alpha=0.3)
        for i in currents:
            axes[1, col].plot(x_deg, lookup(md, "T_xi", md.x, i), lw=1.0, label=f"{i:g} A")
        axes[1, col].set_title(f"{label}: T(x, i)")
        axes[1, col].set_xlabel("x [deg]  (0 = unaligned, 22.5 = aligned)")
        axes[1, col].set_ylabel("T [N.m]")
        axes[1, col].grid(alpha=0.3)
    axes[0, 1].legend(fontsize=7, title="x", title_fontsize=7)
    axes[1, 1].legend(fontsize=7, title="i", title_fontsize=7)
    first = output / "machine_fea_psi_T.png"
    fig.savefig(first, dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    for md, style, label in ((analytic, "--", "analytic"), (fea, "-", "FEA")):
        for i, color in ((2.0, "tab:blue"), (5.0, "tab:orange"), (10.0, "tab:green")):
            per_amp = lookup(md, "T_xi", md.x, i) / i
            ax.plot(np.degrees(md.x), per_amp, style, color=color, lw=1.1, label=f"{label} {i:g} A")
    ax.set_xlabel("x [deg]")
    ax.set_ylabel("T / i [N.m/A]")
    ax.set_title("torque per ampere against position, one phase")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    second = output / "machine_fea_torque_per_amp.png"
    fig.savefig(second, dpi=90)
    plt.close(fig)
    return [first, second]


def section(geometry_toml: Path, output: Path, x_deg: float = 15.0, current: float = 5.0) -> Path:
    """The FE mesh's regions and |B| at one position and current (needs NGSolve)."""
    import matplotlib.tri as mtri
    import ngsolve as ng

    sys.path.insert(0, str(ROOT / "build_scripts"))
    import fea_model

    g = fea_model.load_geometry(geometry_toml)[0]
    problem = fea_model.Problem(g, x_deg)
    problem.solve(current)
    mesh = problem.mesh
    points = np.array([v.point for v in mesh.vertices])
    triangles = np.array([[v.nr for v in el.vertices] for el in mesh.Elements(ng.VOL)])
    B = ng.sqrt(ng.grad(problem.gfu) * ng.grad(problem.gfu))
    centres = points[triangles].mean(axis=1)
    flux_density = np.array([B(mesh(*c)) for c in centres])
    fig, axes = plt.subplots(1, 2, figsize=(12, 6), constrained_layout=True)
    tri = mtri.Triangulation(points[:, 0] * 1e3, points[:, 1] * 1e3, triangles)
    axes[0].triplot(tri, lw=0.15, color="0.3")
    axes[0].set_title(f"mesh: {mesh.ne} triangles, order {g.order} ({problem.fes.ndof} dofs)")
    shown = axes[1].tripcolor(tri, facecolors=flux_density, cmap="viridis", vmin=0, vmax=2.2)
    fig.colorbar(shown, ax=axes[1], label="|B| [T]")
    axes[1].set_title(f"|B| at x = {x_deg:g} deg, phase 1 at {current:g} A")
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xlabel("mm")
    path = output / "machine_fea_section.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fea", type=Path, default=FEA)
    p.add_argument("--analytic", type=Path)
    p.add_argument("--output", type=Path, default=ROOT / "docs" / "img")
    p.add_argument("--section", type=Path, metavar="TOML", help="also draw the FE mesh and |B| (needs NGSolve)")
    args = p.parse_args()
    if args.section is not None:
        print("wrote", section(args.section, args.output))
    fea = machine_data.load(args.fea)
    analytic = machine_data.load(args.analytic or analytic_file())
    for md, label in ((analytic, "analytic"), (fea, "fea")):
        print(label, {k: round(v, 4) for k, v in key_figures(md).items()})
    print("wrote", ", ".join(map(str, plot(fea, analytic, args.output))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
