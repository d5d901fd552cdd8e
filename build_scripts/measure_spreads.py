#!/usr/bin/env python3
"""The measurements behind the reference-trace tolerances (docs/reference-traces.md): how far the
outputs of the paper's 12 closed-loop scenarios move under changes that must pass (another
optimisation level, fused multiply-add as on aarch64, an `fmpy compile` rebuild, a re-run) and
under changes that must fail (a finer internal substep, R +1 %, U_dc -1 %).

    python build_scripts/measure_spreads.py [--work build/spread]     # make tolerances

Per change and scenario it prints the largest deviation of each signal family from the normal
build, absolute and relative to the signal's largest magnitude. Takes about two minutes."""

from __future__ import annotations

import argparse
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python_harness"))
from srm_cosim.drive.run import DriveRun  # noqa: E402
from srm_cosim.locations import fmu_path  # noqa: E402
from srm_cosim.paper.table import run_all  # noqa: E402

sys.path.insert(0, str(ROOT / "build_scripts"))
from reference_spread import MODELS, VARIANTS, build_variant  # noqa: E402

PHYSICAL = {
    "max_substep 25 -> 5 us": {"plant": {"max_substep": 5e-6}},
    "R +1 %": {"plant": {"R": 0.909}},
    "U_dc -1 %": {"plant": {"U_dc": 297.0}},
}
FAMILIES = {
    "currents i[*]": ("plant", "i["),
    "fluxes psi[*]": ("plant", "psi["),
    "torque T_e*": ("plant", "T_e"),
    "speed omega": ("plant", "omega"),
    "duties duty[*]": ("controller", "duty["),
    "controller T_ref*": ("controller", "T_ref"),
    "controller omega_lim": ("controller", "omega_lim"),
}
Runs = dict[tuple[int, float], DriveRun]


def fmpy_rebuild(work: Path) -> Path:
    """Both FMUs rebuilt from their sources/ by `fmpy compile`, as a user's tool would."""
    work.mkdir(parents=True, exist_ok=True)
    for model in MODELS:
        target = work / f"{model}.fmu"
        with zipfile.ZipFile(fmu_path(model)) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                if not item.filename.startswith("binaries/"):
                    zout.writestr(item, zin.read(item.filename))
        subprocess.run(
            [sys.executable, "-m", "fmpy", "compile", str(target)], check=True, capture_output=True, cwd=work
        )
    return work


def deviations(base: Runs, other: Runs, weakest: bool) -> dict[str, tuple[float, float]]:
    """Per signal family, the largest |other - base| within each scenario, absolute and relative to
    the signal's largest magnitude; then the largest over the scenarios, or (weakest) the smallest:
    for a change a tolerance must catch, the scenario where it shows least is the one that counts."""
    per_scenario = []
    for key, run in base.items():
        worst = dict.fromkeys(FAMILIES, (0.0, 0.0))
        for family, (fmu, prefix) in FAMILIES.items():
            for name, y in run.result.signals[fmu].items():
                if name.startswith(prefix):
                    dev = float(np.max(np.abs(y - other[key].result.signals[fmu][name])))
                    rel = dev / (float(np.max(np.abs(y))) or 1.0)
                    worst[family] = (max(worst[family][0], dev), max(worst[family][1], rel))
        per_scenario.append(worst)
    pick = min if weakest else max
    return {f: (pick(w[f][0] for w in per_scenario), pick(w[f][1] for w in per_scenario)) for f in FAMILIES}


def measure(work: Path) -> list[tuple[str, dict[str, tuple[float, float]]]]:
    base = run_all(progress=False)
    changes: list[tuple[str, Callable[[], Runs]]] = [("re-run, same build", lambda: run_all(progress=False))]
    for label, flags in VARIANTS.items():
        changes.append((f"gcc {flags}", lambda f=flags, d=work / label: _run_with(build_variant(f, d)["plant"].parent)))
    changes.append(("fmpy compile rebuild", lambda: _run_with(fmpy_rebuild(work / "fmpy"))))
    rows = [(label, deviations(base, make(), weakest=False)) for label, make in changes]
    for label, overrides in PHYSICAL.items():
        other = run_all(progress=False, overrides=overrides)
        rows.append((f"{label} (weakest scenario)", deviations(base, other, weakest=True)))
    return rows


def _run_with(folder: Path) -> Runs:
    return run_all(plant=folder / "SRMPlant.fmu", controller=folder / "DPTCController.fmu", progress=False)


def markdown(rows: list[tuple[str, dict[str, tuple[float, float]]]]) -> str:
    header = "| change | " + " | ".join(FAMILIES) + " |"
    lines = [header, "|---" * (len(FAMILIES) + 1) + "|"]
    for label, worst in rows:
        cells = [f"{a:.1e} ({r:.0e})" if a else "0" for a, r in worst.values()]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--work", type=Path, default=ROOT / "build" / "spread")
    args = parser.parse_args(argv)
    print(
        "largest deviation from the normal build over the 12 table scenarios: absolute (relative to the "
        "signal's largest magnitude)\n"
    )
    print(markdown(measure(args.work)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
