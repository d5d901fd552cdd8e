"""TODO docstring."""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path
from typing import Any

from srm_cosim.cli.common import add_engine_options, positive
from srm_cosim.drive.options import check_sets, method_number, parse_sets
from srm_cosim.drive.scenario import (
    DEFAULT_CONTROLLER,
    DEFAULT_PLANT,
    default_map,
)
from srm_cosim.fmi.fmu import model_description


def cmd_table(args: argparse.Namespace) -> int:
    from srm_cosim.machine.catalogue import resolve
    from srm_cosim.paper.table import run_machine_tables, run_table

    sets = parse_sets(args.sets)
    cmap = default_map(args.plant, args.controller)
    check_sets(sets, {name: model_description(spec.path) for name, spec in cmap.fmus.items()})
    machines = [resolve(m) for m in args.machines]
    run = run_table if not machines else partial(run_machine_tables, machines=machines)
    run(
        args.output,
        plant=args.plant,
        controller=args.controller,
        speeds=args.speeds,
        methods=args.methods,
        stop_periods=args.periods,
        progress=not args.quiet,
        overrides=sets,
        workers=args.workers,
        scheduler=args.scheduler,
    )
    return 0


def add_table_parser(sub: Any) -> None:
    t = sub.add_parser(
        "table",
        help="reproduce the paper's comparison: 4 methods x 200/400/800 rpm at 5 N.m",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    t.add_argument("--output", type=Path, default=Path("results") / "table", help="folder for the table and figures")
    t.add_argument("--plant", type=Path, default=DEFAULT_PLANT, help="the plant FMU")
    t.add_argument("--controller", type=Path, default=DEFAULT_CONTROLLER, help="the controller FMU")
    t.add_argument(
        "--speeds", type=positive("rpm"), nargs="+", default=[200.0, 400.0, 800.0], help="speed references [rpm]"
    )
    t.add_argument(
        "--methods",
        type=method_number,
        nargs="+",
        default=[1, 2, 3, 4],
        help="ditc, fcs-mptc, pwm-ditc, dptc (or 1..4)",
    )
    t.add_argument(
        "--periods",
        type=positive("electrical periods", integer=True),
        default=12,
        help="electrical periods simulated per run (at least 0.2 s)",
    )
    t.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="FMU.VAR=VALUE",
        help="a parameter for every run, e.g. controller.theta_on=0",
    )
    t.add_argument(
        "--machine",
        dest="machines",
        action="append",
        default=[],
        metavar="analytic|fea|FILE",
        help="the machine of both FMUs (repeatable: one table per machine, side by side; docs/machine-fea.md)",
    )
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    add_engine_options(t, serial_default=True)
