"""`srm-cosim study`: its options and command. The study runs in srm_cosim.paper.study_run (its
CSVs in --output); its report and figures are written by srm_cosim.report (study_markdown,
study_figures)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from srm_cosim.cli.common import add_engine_options, output_folder
from srm_cosim.drive.scenario import DEFAULT_CONTROLLER, DEFAULT_PLANT
from srm_cosim.errors import UserError
from srm_cosim.machine.catalogue import resolve
from srm_cosim.paper.study import StudyConfig
from srm_cosim.paper.study_run import Plan, StudyResult, run_study
from srm_cosim.report.study_figures import write_figures
from srm_cosim.report.study_markdown import write_report
from srm_cosim.sweep.engine import Engine


def add_study_parser(
    sub: Any, default_plant: Path = DEFAULT_PLANT, default_controller: Path = DEFAULT_CONTROLLER
) -> None:
    s = sub.add_parser(
        "study",
        help="the paper study: protocol, best angles, copper-loss bound, sweeps, mismatch (docs/study.md)",
    )
    s.add_argument("--output", type=Path, default=Path("results") / "study", help="folder for the CSVs")
    s.add_argument("--report", type=Path, default=Path("docs") / "study.md", help="the report to (re)write")
    s.add_argument("--figures", type=Path, help="folder for the figures the report links (none: the --output folder)")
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


def check_machine_files(args: argparse.Namespace) -> None:
    for option, path in (("--plant-machine", args.plant_machine), ("--controller-machine", args.controller_machine)):
        if path is not None and not Path(path).is_file():
            raise FileNotFoundError(f"{option} {path}: no such machine-data file")


def study_config(args: argparse.Namespace) -> StudyConfig:
    """The FMUs and their machine data from the options (--machine, or --plant-machine and
    --controller-machine)."""
    if args.machine is None:
        return StudyConfig(args.plant, args.controller, args.plant_machine, args.controller_machine)
    if args.plant_machine is not None or args.controller_machine is not None:
        raise UserError("--machine: sets both FMUs' machine data; not with --plant-machine or --controller-machine")
    m = resolve(args.machine)
    return StudyConfig(
        args.plant, args.controller, m.plant_data, m.controller_data, machine_parameters=tuple(m.parameters.items())
    )


def run(args: argparse.Namespace, config: StudyConfig, plan: Plan) -> StudyResult:
    """The study in this process, or on the sweep's engine (--workers, --scheduler)."""
    if args.workers is None and not args.scheduler:
        return run_study(config, plan, args.output, not args.quiet)
    with Engine(workers=args.workers, scheduler=args.scheduler, progress=False, use_env=False) as engine:
        return run_study(config, plan, args.output, not args.quiet, engine)


def cmd_study(args: argparse.Namespace) -> int:
    check_machine_files(args)
    if args.workers is not None and args.scheduler:
        raise UserError("--workers: a local cluster; with --scheduler the cluster's workers run the simulations")
    # the folders made before the runs, not after them: a bad one is refused before any work is lost
    folder = output_folder(args.figures, "--figures") if args.figures is not None else args.output
    config = study_config(args)
    res = run(args, config, Plan.quick() if args.quick else Plan.full())
    figures = write_figures(res, folder)
    write_report(res, args.report, args.output, folder)
    print(f"study: {res.runs} runs in {res.seconds:.0f} s; wrote {args.report} and {len(figures)} figures in {folder}")
    problems = res.bound_below_every_method() + res.best_not_worse_than_neighbours()
    for p in problems:
        print(f"check failed: {p}")
    return 1 if problems else 0
