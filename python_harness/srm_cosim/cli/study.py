"""`srm-cosim study`: its options and command (the work is in study.py and study_report.py,
imported only when the command runs, as they pull in scipy and matplotlib)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from srm_cosim.cli.common import add_engine_options
from srm_cosim.errors import UserError


def add_study_parser(sub: Any, default_plant: Path, default_controller: Path) -> None:
    s = sub.add_parser(
        "study",
        help="the paper study: protocol, best angles, copper-loss bound, sweeps, mismatch (docs/study.md)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    s.add_argument("--output", type=Path, default=Path("results") / "study", help="folder for the figures and CSVs")
    s.add_argument("--report", type=Path, default=Path("docs") / "study.md", help="the report to (re)write")
    s.add_argument("--plant", type=Path, default=default_plant, help="the plant FMU")
    s.add_argument("--controller", type=Path, default=default_controller, help="the controller FMU")
    s.add_argument(
        "--machine",
        metavar="analytic|fea|FILE",
        help="the machine of both FMUs, as for srm-cosim table (docs/machine-fea.md); or the two options below",
    )
    s.add_argument("--plant-machine", type=Path, help="machine data for the plant (default: the file it ships)")
    s.add_argument("--controller-machine", type=Path, help="machine data for the controller (default: its own)")
    s.add_argument("--quick", action="store_true", help="the reduced form the test suite runs (200 rpm, coarse grids)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    add_engine_options(s, serial_default=True)


def cmd_study(args: argparse.Namespace) -> int:
    from srm_cosim.paper.study import StudyConfig
    from srm_cosim.paper.study_run import Plan, run_study

    for option, path in (("--plant-machine", args.plant_machine), ("--controller-machine", args.controller_machine)):
        if path is not None and not Path(path).is_file():
            raise FileNotFoundError(f"{option} {path}: no such machine-data file")
    if args.workers is not None and args.scheduler:
        raise UserError("--workers: a local cluster; with --scheduler the cluster's workers run the simulations")
    config = StudyConfig(args.plant, args.controller, args.plant_machine, args.controller_machine)
    if args.machine is not None:
        from srm_cosim.machine.catalogue import resolve

        if args.plant_machine is not None or args.controller_machine is not None:
            raise UserError("--machine: sets both FMUs' machine data; not with --plant-machine or --controller-machine")
        m = resolve(args.machine)
        config = StudyConfig(
            args.plant, args.controller, m.plant_data, m.controller_data, machine_parameters=tuple(m.parameters.items())
        )
    plan = Plan.quick() if args.quick else Plan.full()
    if args.workers is None and not args.scheduler:
        res = run_study(config, plan, args.output, args.report, not args.quiet)
    else:
        from srm_cosim.sweep.engine import Engine

        with Engine(workers=args.workers, scheduler=args.scheduler, progress=False, use_env=False) as engine:
            res = run_study(config, plan, args.output, args.report, not args.quiet, engine)
    print(
        f"study: {res.runs} runs in {res.seconds:.0f} s; wrote {args.report} and {len(res.figures)} figures in "
        f"{args.output}"
    )
    problems = res.bound_below_every_method() + res.best_not_worse_than_neighbours()
    for p in problems:
        print(f"check failed: {p}")
    return 1 if problems else 0
