"""`srm-cosim info FMU`: what an FMU is to the master (FMI version, the interfaces it offers
and the one the master runs), its variables as the connection map names them (an FMI 3.0
array as its elements), and which of the drive's signals it offers for the plant and the
controller role; `srm-cosim fmus`: where our FMUs are."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription

from srm_cosim.cli.common import output_folder
from srm_cosim.drive.metrics import EXACT_SIGNALS
from srm_cosim.drive.scenario import Scenario, drive_connections
from srm_cosim.fmi.flat import FlatDescription
from srm_cosim.fmi.fmu import FmuFileError, model_description
from srm_cosim.fmi.kinds import SUPPORTED, UnsupportedFmu, describe, kind_of
from srm_cosim.locations import MODELS, fmu_path


def role_signals() -> dict[str, tuple[list[str], list[str]]]:
    """Per role, the inputs and outputs the drive wires or drives (the wiring any plant can have,
    its currents as i, and the scenario)."""
    connections, scenario = drive_connections(), Scenario()
    found = {}
    for role in ("plant", "controller"):
        inputs = [c.target for c in connections if c.target_fmu == role]
        inputs += [s.variable for s in scenario.inputs() if s.fmu == role and s.variable not in inputs]
        outputs = list(dict.fromkeys(c.source for c in connections if c.source_fmu == role))
        found[role] = (inputs, outputs + (["T_e"] if role == "plant" else []))
    return found


def _interface_lines(path: Path, md: ModelDescription) -> list[str]:
    lines = [f"{md.modelName}  ({describe(md)}, GUID {md.guid})"]
    try:
        lines.append(f"  the master runs it as {kind_of(path, md).label}")
    except UnsupportedFmu:
        lines.append(f"  the master cannot run it: it runs {SUPPORTED}")
    for label, interface in (("Co-Simulation", md.coSimulation), ("Model Exchange", md.modelExchange)):
        if interface is None:
            continue
        extra = ""
        if label == "Co-Simulation":
            extra = f", variable step {'yes' if interface.canHandleVariableCommunicationStepSize else 'no'}"
        else:
            extra = f", {md.numberOfContinuousStates} states, {md.numberOfEventIndicators} event indicators"
        lines.append(f"  {label}: modelIdentifier {interface.modelIdentifier}{extra}")
    if md.defaultExperiment and md.defaultExperiment.stepSize:
        lines.append(f"  default step {md.defaultExperiment.stepSize} s")
    return lines


def _drive_lines(md: ModelDescription) -> list[str]:
    """Which of each role's drive signals the FMU has (as Real variables of that causality)."""
    reals = {(v.name, v.causality) for v in md.modelVariables if v.type == "Real"}
    lines = ["  drive signals (docs/examples/default_map.toml and the scenario's inputs):"]
    for role, (inputs, outputs) in role_signals().items():
        wanted = [(n, "input") for n in inputs] + [(n, "output") for n in outputs]
        lacking = [f"{c} {n}" for n, c in wanted if (n, c) not in reals]
        have = len(wanted) - len(lacking)
        verdict = "all" if not lacking else "none" if not have else f"lacks {', '.join(lacking)}"
        lines.append(f"    as the {role}: {have} of {len(wanted)}, {verdict}")
    stats = [n for n in EXACT_SIGNALS if (n, "output") in reals]
    listed = ", ".join(stats) if stats else "none"
    lines.append(
        f"    as the plant, the exact per-step statistics of the figures of merit: {listed}"
        + ("" if len(stats) == len(EXACT_SIGNALS) else " (the figures missing them are sampled)")
    )
    return lines


HEADER = ("causality", "name", "type", "unit", "start", "description")


def variable_table(rows: Sequence[Sequence[str]]) -> list[str]:
    """The variables as a table whose columns stay aligned for any values: each column as wide as
    its widest entry, the header's included; the description last, unpadded."""
    widths = [max(len(r[k]) for r in [HEADER, *rows]) for k in range(len(HEADER) - 1)]
    return ["  " + "  ".join([*(c.ljust(w) for c, w in zip(r[:-1], widths)), r[-1]]).rstrip() for r in [HEADER, *rows]]


def cmd_info(args: argparse.Namespace) -> int:
    md = model_description(args.fmu)
    print("\n".join(_interface_lines(args.fmu, md) + _drive_lines(md)))
    native = md.elements if isinstance(md, FlatDescription) else {}
    rows = []
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
        element = native.get(v.valueReference)
        kind = v.type if element is None else element.type  # an FMI 3.0 variable: its own type
        start = "" if v.start is None else str(v.start)
        rows.append((v.causality, v.name, kind, unit, start, v.description or ""))
    order = {"input": 0, "output": 1, "parameter": 2}
    rows.sort(key=lambda r: order.get(r[0], 3))
    print("\n".join(variable_table(rows)))
    return 0


def add_info_parser(sub: Any) -> None:
    i = sub.add_parser("info", help="show an FMU's variables as the connection map sees them")
    i.add_argument(
        "fmu", type=Path, help="the .fmu file (FMI 1.0, 2.0 or 3.0: an FMU the master cannot run is still described)"
    )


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
