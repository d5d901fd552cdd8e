"""srm-cosim run: one scenario co-simulated, its figures of merit printed, its traces and figures
written; or an SSP archive run as it is (--ssp)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from srm_cosim.cli.common import Option, Parser, declare, output_folder, positive, window_span
from srm_cosim.cosim.connections import ConnectionMap, MapError, load_map
from srm_cosim.cosim.limits import NONFINITE, limits_from
from srm_cosim.cosim.master import SimulationError
from srm_cosim.drive.options import (
    check_map_conflicts,
    check_method,
    check_sets,
    check_window,
    method_number,
    parse_sets,
    stop_time_for,
)
from srm_cosim.drive.presets import PRESETS
from srm_cosim.drive.run import DriveRun, WindowError, run_drive
from srm_cosim.drive.scenario import (
    DEFAULT_CONTROLLER,
    DEFAULT_PLANT,
    METHODS,
    Profile,
    Scenario,
    check_operating_point,
    default_map,
)
from srm_cosim.drive.summary import format_figures
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import model_description
from srm_cosim.interop.ssp import read_ssp, scenario_of
from srm_cosim.report.run import plot_run

# the `run` command's options, in --help order
RUN_OPTIONS: tuple[Option, ...] = (
    (
        ("--method",),
        dict(
            type=method_number,
            default=None,
            help=(
                "torque control of our controller: ditc, fcs-mptc, pwm-ditc or dptc; when not given, dptc "
                "for a controller that has the 'method' parameter"
            ),
        ),
    ),
    (
        ("--speed",),
        dict(
            default="400",
            help="speed reference [rpm]: a number, steps t:v,... (t in s) or a CSV of time [s], speed [rpm]",
        ),
    ),
    (("--load",), dict(default="5", help="load torque [N.m], opposing the rotation: a number, steps t:v,... or a CSV")),
    (
        ("--stop-time",),
        dict(
            type=positive("seconds"),
            default=None,
            help="simulated time [s]; when not given 12 electrical periods at the initial speed, at least 0.2 s",
        ),
    ),
    (("--step",), dict(type=positive("seconds"), default=0.0001, help="communication step [s] (10 kHz)")),
    (("--plant",), dict(type=Path, default=DEFAULT_PLANT, help="the plant FMU (without --connections)")),
    (("--controller",), dict(type=Path, default=DEFAULT_CONTROLLER, help="the controller FMU (without --connections)")),
    (("--connections",), dict(type=Path, help="a TOML/JSON connection map instead of the default wiring")),
    (
        ("--coupling",),
        dict(
            choices=["jacobi", "gauss-seidel"],
            default=None,
            help=(
                "jacobi: the one-period delay of a real drive; gauss-seidel: ideal, no delay (default: the "
                "map's, else jacobi)"
            ),
        ),
    ),
    (
        ("--pwm",),
        dict(
            choices=["carrier", "average"],
            default="carrier",
            help="the plant's converter: 10 kHz carrier with exact edges, or the average voltage",
        ),
    ),
    (
        ("--speed-mode",),
        dict(
            choices=["free", "held"],
            default="free",
            help="free: the mechanics integrate the torque; held: a dynamometer holds the reference speed",
        ),
    ),
    (
        ("--control-mode",),
        dict(
            choices=["speed", "torque"],
            default="speed",
            help="speed: the PI speed loop makes T_ref; torque: T_ref = the load value",
        ),
    ),
    (
        ("--no-operating-point",),
        dict(
            action="store_true", help="start from standstill with the speed integrator at 0, not at the operating point"
        ),
    ),
    (("--decimation",), dict(type=positive("steps", integer=True), default=1, help="record every n-th step")),
    (
        ("--kernel",),
        dict(
            choices=["native", "python"],
            default=None,
            help=(
                "what steps the co-simulation: the native C kernel or the Python loop, bit-identical "
                "results (default: native when it loads here, else python, said in a note)"
            ),
        ),
    ),
    (
        ("--preset",),
        dict(
            choices=sorted(PRESETS),
            default=None,
            help=(
                "a drive preset beneath the map's parameters and --set: bench = converter losses, dead time, a "
                "soft DC link and real sensors (docs/study.md); ideal = every FMU's defaults "
                "(default: the map's preset, else none)"
            ),
        ),
    ),
    (
        ("--set",),
        dict(
            dest="sets",
            action="append",
            default=[],
            metavar="FMU.VAR=VALUE",
            help="a parameter or start value of an FMU of the run, repeatable, e.g. plant.U_dc=280",
        ),
    ),
    (("--output",), dict(type=Path, default=Path("results"), help="folder for the CSVs and figures")),
    (
        ("--plot",),
        dict(
            choices=["overview", "steady", "both"],
            default=None,
            help=(
                "the figures to write: the whole run (drive_overview.png), two electrical periods of the "
                "steady state (drive.png), or both; when not given, steady for a constant operating point, "
                "overview when the speed or load changes"
            ),
        ),
    ),
    (
        ("--window",),
        dict(
            type=window_span,
            default=None,
            metavar="T0:T1",
            help=(
                "the figures of merit over the whole electrical periods inside [T0, T1] s (at least 4) "
                "instead of those after the first 30 %% of the run"
            ),
        ),
    ),
    (("--no-plot",), dict(action="store_true", help="write no figure")),
    (("--quiet",), dict(action="store_true", help="no progress bar")),
    (
        ("--isolate",),
        dict(
            action="store_true",
            help=(
                "run the FMUs in a child process: if one crashes (a segmentation fault), what was recorded "
                "until then is still written and the message names the FMU and the time (Linux, macOS)"
            ),
        ),
    ),
    (
        ("--call-timeout",),
        dict(
            type=positive("s"),
            default=None,
            metavar="SECONDS",
            help=(
                "end the run when one FMU call takes longer than this (wall clock), naming the FMU, the call "
                "and the time, and write what was recorded; the FMUs then run in a child process, which is "
                "killed (as with --isolate; the map's coupling.call_timeout; default: no limit)"
            ),
        ),
    ),
    (
        ("--memory-limit",),
        dict(
            type=positive("MB"),
            default=None,
            metavar="MB",
            help=(
                "cap the memory the FMUs may add (the child process's address space, as with --isolate; "
                "the map's coupling.memory_limit; default: no limit)"
            ),
        ),
    ),
    (
        ("--on-nonfinite",),
        dict(
            choices=NONFINITE,
            default=None,
            help=(
                "a NaN or Inf output of an FMU: stop the run there (default, keeping the rows before it) or "
                "warn once per variable (the map's coupling.nonfinite)"
            ),
        ),
    ),
    (
        ("--log-limit",),
        dict(
            type=positive("lines", integer=True),
            default=None,
            metavar="LINES",
            help=(
                "log messages kept per FMU and run; further ones are counted and the count printed at the end "
                "(the map's coupling.log_lines; default 10,000, and 4,000,000 bytes: coupling.log_bytes)"
            ),
        ),
    ),
    (
        ("--allow-unit-mismatch",),
        dict(
            action="store_true",
            help="run connections whose units differ in dimension or cannot be checked, unconverted (noted)",
        ),
    ),
    (
        ("--ssp",),
        dict(
            type=Path,
            help=(
                "run an SSP 1.0 archive (srm-cosim export-ssp writes one): its FMUs, connections, start "
                "values and default experiment instead of the default wiring and scenario"
            ),
        ),
    ),
    (
        ("--parameter-set",),
        dict(
            metavar="NAME",
            help=(
                "with --ssp: the parameter set (.ssv in the archive) to apply over the SSD's bindings, e.g. ditc_800rpm"
            ),
        ),
    ),
)

# what an SSP brings itself: these options cannot be given with --ssp
SSP_SUPPLIES = (
    "method",
    "speed",
    "load",
    "step",
    "plant",
    "controller",
    "connections",
    "pwm",
    "speed_mode",
    "control_mode",
    "no_operating_point",
)


def add_run_parser(sub: Any) -> argparse.ArgumentParser:
    help = "co-simulate one scenario and print its figures of merit"
    parser = sub.add_parser("run", help=help)
    return declare(parser, RUN_OPTIONS)


def given_options(argv: list[str]) -> set[str]:
    """The destinations of the `run` options given on the command line, as argparse matches them
    (an exact option string, or a unique prefix of one)."""
    run = add_run_parser(Parser(prog="srm-cosim").add_subparsers())
    given = set()
    for token in argv:
        if not token.startswith("--"):
            continue
        key = token.split("=", 1)[0]
        hits = [a for a in run._actions if key in a.option_strings]
        hits = hits or [a for a in run._actions if any(o.startswith(key) for o in a.option_strings)]
        if len(hits) == 1:
            given.add(hits[0].dest)
    return given


def checked_sets(args: argparse.Namespace, cmap: ConnectionMap) -> dict[str, dict[str, Any]]:
    sets = parse_sets(args.sets)
    check_sets(sets, {name: model_description(spec.path) for name, spec in cmap.fmus.items()})
    return sets


def _drive(args: argparse.Namespace, scenario: Scenario, cmap: ConnectionMap, **options: Any) -> DriveRun | None:
    """The run, or None when it failed: then what was recorded until the failure is written."""
    options_given = {
        "call_timeout": args.call_timeout,
        "memory_limit": args.memory_limit,
        "nonfinite": args.on_nonfinite,
        "log_lines": args.log_limit,
    }
    cmap = dataclasses.replace(cmap, limits=limits_from(options_given, "run option", base=cmap.limits))
    try:
        return run_drive(
            scenario,
            cmap=cmap,
            coupling=args.coupling,
            overrides=checked_sets(args, cmap),
            decimation=args.decimation,
            progress=False if args.quiet else None,
            allow_unit_mismatch=args.allow_unit_mismatch,
            kernel=args.kernel,
            preset=args.preset,
            **options,
        )
    except SimulationError as exc:
        written = exc.result.write_csv(args.output)
        print(f"srm-cosim: {exc}", file=sys.stderr)
        print(f"srm-cosim: kept what was recorded until then: {', '.join(map(str, written))}", file=sys.stderr)
        for note in exc.result.notes:
            if "log lines" in note and "dropped" in note:
                print(f"note: {note}", file=sys.stderr)
        return None


def _report(args: argparse.Namespace, run: DriveRun) -> int:
    print(format_figures(run))
    for note in run.result.notes:
        print(f"note: {note}")
    written = run.result.write_csv(args.output)
    if not args.no_plot:
        written += plot_run(run, args.output, args.plot)
    print("wrote " + ", ".join(map(str, written)))
    return 0


def check_ssp_options(args: argparse.Namespace) -> None:
    """No option that the SSP itself supplies is given with --ssp (MapError naming them)."""
    clash = sorted(f"--{d.replace('_', '-')}" for d in given_options(args.argv) if d in SSP_SUPPLIES)
    if clash:
        raise MapError(
            f"--ssp {args.ssp}: {', '.join(clash)} cannot be given with --ssp, the SSP sets it "
            "(choose a --parameter-set, or --set FMU.VAR=VALUE)"
        )


def cmd_run_ssp(args: argparse.Namespace) -> int:
    check_ssp_options(args)
    output_folder(args.output)
    system = read_ssp(args.ssp, args.parameter_set)
    run = _drive(args, scenario_of(system, args.stop_time), system.cmap, apply_scenario=False)
    if run is None:
        return 1
    print(f"{args.ssp}" + (f", parameter set {system.applied}" if system.applied else ", the SSD's bindings"))
    return _report(args, run)


def scenario_from_options(args: argparse.Namespace, cmap: ConnectionMap) -> Scenario:
    """The scenario the options describe, checked against the map's FMUs."""
    speed = Profile.parse(args.speed, "--speed")
    load = Profile.parse(args.load, "--load")
    check_operating_point(speed, load)
    check_method(args.method, cmap, {name: model_description(spec.path) for name, spec in cmap.fmus.items()})
    stop = args.stop_time if args.stop_time is not None else stop_time_for(cmap, speed.initial(), args.step)
    if args.window is not None:
        check_window(args.window, stop, args.decimation)
    return Scenario(
        method=args.method or METHODS["dptc"],
        speed=speed,
        load=load,
        stop_time=stop,
        step_size=args.step,
        speed_mode=args.speed_mode,
        control_mode=args.control_mode,
        pwm=args.pwm,
        start_at_operating_point=not args.no_operating_point,
    )


def cmd_run(args: argparse.Namespace) -> int:
    if args.ssp is not None:
        return cmd_run_ssp(args)
    if args.parameter_set is not None:
        raise MapError(f"--parameter-set {args.parameter_set}: only with --ssp FILE.ssp")
    cmap = load_map(args.connections) if args.connections else default_map(args.plant, args.controller)
    check_map_conflicts(cmap, given_options(args.argv))
    output_folder(args.output)
    scenario = scenario_from_options(args, cmap)
    try:
        run = _drive(
            args, scenario, cmap, plant=args.plant, controller=args.controller, window=args.window, isolate=args.isolate
        )
    except WindowError as exc:
        raise UserError(f"--window {args.window[0]:g}:{args.window[1]:g}: {exc.reason}") from None
    return 1 if run is None else _report(args, run)
