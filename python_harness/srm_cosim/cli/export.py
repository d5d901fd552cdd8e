"""`srm-cosim export-ssp` and `export-fmu`: the drive as an SSP archive (interop/ssp.py) or as one
FMU (interop/drive_fmu.py), with their options."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from srm_cosim.cosim.connections import load_map
from srm_cosim.drive.options import (
    method_number,
)
from srm_cosim.drive.presets import PRESETS
from srm_cosim.drive.run import with_preset
from srm_cosim.drive.scenario import (
    DEFAULT_CONTROLLER,
    DEFAULT_PLANT,
    default_map,
)
from srm_cosim.interop.drive_fmu import build_drive_fmu
from srm_cosim.interop.ssp import export_drive_ssp


def add_export_parsers(sub: Any) -> None:
    e = sub.add_parser(
        "export-ssp",
        help="write the drive (default map, or a connection map) as an SSP 1.0 archive with a parameter set "
        "per method and operating point of the paper's table",
    )
    e.add_argument("output", type=Path, metavar="OUT.ssp", help="the archive to write (its folder must exist)")
    e.add_argument("--connections", type=Path, help="a TOML/JSON connection map instead of the default wiring")
    e.add_argument("--plant", type=Path, default=DEFAULT_PLANT, help="the plant FMU (without --connections)")
    e.add_argument(
        "--controller", type=Path, default=DEFAULT_CONTROLLER, help="the controller FMU (without --connections)"
    )
    e.add_argument(
        "--method",
        dest="methods",
        type=method_number,
        nargs="+",
        default=[4, 1, 2, 3],
        help="the methods to offer sets for (default: all four, 4 1 2 3); the SSD binds the first at 400 rpm",
    )
    e.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default=None,
        help="a drive preset whose values every set carries, beneath the map's (default: the map's, else none)",
    )
    f = sub.add_parser(
        "export-fmu",
        help="build one FMI 2.0 Co-Simulation FMU of plant plus controller (fmu_manipulation_toolbox container)",
    )
    f.add_argument("output", type=Path, metavar="OUT.fmu", help="the FMU to write (its folder must exist)")
    f.add_argument("--plant", type=Path, default=DEFAULT_PLANT, help="the plant FMU")
    f.add_argument("--controller", type=Path, default=DEFAULT_CONTROLLER, help="the controller FMU")


def cmd_export_ssp(args: argparse.Namespace) -> int:

    cmap = load_map(args.connections) if args.connections else default_map(args.plant, args.controller)
    cmap = with_preset(cmap, args.preset)
    path, sets = export_drive_ssp(args.output, cmap, args.methods)
    print(
        f"wrote {path}: {len(cmap.fmus)} FMUs, {len(cmap.connections)} connections, {len(sets)} parameter sets "
        f"({', '.join(s.name for s in sets)}); the SSD binds {sets[0].name}"
    )
    return 0


def cmd_export_fmu(args: argparse.Namespace) -> int:

    path = build_drive_fmu(args.output, args.plant, args.controller)
    print(f"wrote {path}")
    return 0
