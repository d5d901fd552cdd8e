#!/usr/bin/env python3
"""Measures what the tube tolerances of the reference cases must absorb and must not: per case
family and signal, the largest deviation from the shipped (-O2) references of FMUs built with
other compiler flags, and of a physically different plant (R +1 %). The numbers behind
docs/reference-traces.md, "Tolerances".

    python build_scripts/reference_spread.py                 builds the variants, prints a table (~10 s)
    python build_scripts/reference_spread.py --markdown      the same as a markdown table
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VARIANTS = {"O0": "-O0", "O3": "-O3", "FMA": "-mfma -ffp-contract=fast"}
MODELS = ("SRMPlant", "DPTCController")


def build_variant(flags: str, out: Path) -> dict[str, Path]:
    """Both FMUs with extra C flags into out/, built in out/build (not over the release objects)."""
    for model in MODELS:
        subprocess.run(
            [
                sys.executable,
                str(ROOT / "build_scripts" / "build_fmu.py"),
                model,
                f"--extra-cflags={flags}",
                "--out-dir",
                str(out),
                "--build-dir",
                str(out / "build"),
            ],
            check=True,
            capture_output=True,
        )
    return {"plant": out / "SRMPlant.fmu", "controller": out / "DPTCController.fmu"}


def family(case: str) -> str:
    """SRMPlant/held_200rpm_carrier -> SRMPlant carrier; drive/dptc_400rpm -> drive dptc."""
    top, name = case.split("/", 1)
    if top == "SRMPlant":
        return f"SRMPlant {name.rsplit('_', 1)[-1]}"
    if name.startswith("dptc_speed"):
        return "drive dynamic"
    method = re.sub(r"_\d+rpm$", "", name)
    return f"{top} {method}"


def deviations(outcomes: list) -> dict[tuple[str, str], float]:
    """(family, signal) -> largest |result - reference| over the family's cases."""
    worst: dict[tuple[str, str], float] = defaultdict(float)
    for o in outcomes:
        if o.error:
            worst[(family(o.case.name), "(run failed)")] = float("inf")
        for report in o.reports:
            for s in report.signals:
                key = (family(o.case.name), s.name)
                worst[key] = max(worst[key], s.max_abs)
    return worst


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(ROOT / "python_harness"))
    from srm_cosim.traces.run import assign_roles, check_case
    from srm_cosim.traces.store import REFERENCES, find_cases
    from srm_cosim.traces.update import start_value

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--markdown", action="store_true")
    parser.add_argument("--build-dir", type=Path, default=ROOT / "build" / "spread")
    args = parser.parse_args(argv)
    cases = find_cases(REFERENCES)
    columns: dict[str, dict[tuple[str, str], float]] = {}
    for label, flags in VARIANTS.items():
        fmus = build_variant(flags, args.build_dir / label)
        outcomes = []
        for case in cases:
            roles = assign_roles(case, None) or {}
            outcomes.append(check_case(case, {role: fmus[role] for role in roles}))
        columns[label] = deviations(outcomes)
    # R +1 %: the plant's, in every case that has a plant; the controller alone has none, there
    # its own R (the resistance its predictions assume) is the model that differs
    outcomes = []
    for case in cases:
        roles = assign_roles(case, None) or {}
        role = "plant" if "plant" in roles else "controller"
        R = start_value(roles[role], "R")
        outcomes.append(check_case(case, roles, overrides={role: {"R": 1.01 * R}}))
    columns["R+1%"] = deviations(outcomes)
    keys = sorted({k for c in columns.values() for k in c})
    head = ["family", "signal", *columns]
    rows = [[f, s, *(f"{columns[c].get((f, s), float('nan')):.2g}" for c in columns)] for f, s in keys]
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for row in rows:
            print("| " + " | ".join(row) + " |")
    else:
        widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head))]
        for row in [head, *rows]:
            print("  ".join(c.ljust(w) for c, w in zip(row, widths)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
