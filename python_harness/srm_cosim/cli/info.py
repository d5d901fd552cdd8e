"""TODO docstring."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from srm_cosim.cli.common import output_folder
from srm_cosim.fmi.fmu import FmuFileError, model_description
from srm_cosim.locations import MODELS, fmu_path


def cmd_info(args: argparse.Namespace) -> int:
    md = model_description(args.fmu)
    print(f"{md.modelName}  (FMI {md.fmiVersion}, GUID {md.guid})")
    if md.coSimulation:
        cs = md.coSimulation
        print(
            f"  Co-Simulation: modelIdentifier {cs.modelIdentifier}, variable step "
            f"{'yes' if cs.canHandleVariableCommunicationStepSize else 'no'}"
        )
    if md.defaultExperiment and md.defaultExperiment.stepSize:
        print(f"  default step {md.defaultExperiment.stepSize} s")
    rows = []
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
        rows.append((v.causality, v.name, v.type, unit, "" if v.start is None else str(v.start), v.description or ""))
    order = {"input": 0, "output": 1, "parameter": 2}
    rows.sort(key=lambda r: order.get(r[0], 3))
    widths = [max(len(r[k]) for r in rows) for k in range(5)]
    print("  " + "  ".join(h.ljust(w) for h, w in zip(("causality", "name", "type", "unit", "start"), widths)))
    for r in rows:
        print("  " + "  ".join(c.ljust(w) for c, w in zip(r[:5], widths)) + "  " + r[5])
    return 0


def add_info_parser(sub: Any) -> None:
    i = sub.add_parser("info", help="show an FMU's variables as the connection map sees them")
    i.add_argument("fmu", type=Path)


def add_fmus_parser(sub: Any) -> None:
    f = sub.add_parser("fmus", help="where our FMUs are (dist/ of a checkout, or those installed with the package)")
    f.add_argument("--copy-to", type=Path, metavar="DIR", help="copy SRMPlant.fmu and DPTCController.fmu into DIR")


def cmd_fmus(args: argparse.Namespace) -> int:
    import shutil

    paths = [fmu_path(model) for model in MODELS]
    for path in paths:
        if not path.is_file():
            raise FmuFileError(
                f"FMU '{path}' does not exist: in a checkout `make fmus` builds it; a wheel from "
                "`make wheel` carries it"
            )
        print(path)
    if args.copy_to:
        output_folder(args.copy_to, "--copy-to")
        for path in paths:
            print(f"copied to {shutil.copy2(path, args.copy_to / path.name)}")
    return 0
