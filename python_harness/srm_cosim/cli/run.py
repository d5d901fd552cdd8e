"""TODO docstring."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from fmpy.model_description import ModelDescription

from srm_cosim.cli.common import Parser, output_folder
from srm_cosim.cosim.connections import MapError, load_map
from srm_cosim.cosim.master import SimulationError
from srm_cosim.drive.options import (
    check_map_conflicts,
    check_sets,
    check_window,
    method_number,
    parse_sets,
    positive,
    window_span,
)
from srm_cosim.drive.run import WindowError, machine_geometry, run_drive, run_length
from srm_cosim.drive.scenario import (
    DEFAULT_CONTROLLER,
    DEFAULT_PLANT,
    METHOD_NAMES,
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


def add_run_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "run",
        help="co-simulate one scenario and print its figures of merit",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "--method",
        type=method_number,
        default=None,
        help="torque control of our controller: ditc, fcs-mptc, pwm-ditc or dptc; when not given, dptc "
        "for a controller that has the 'method' parameter",
    )
    p.add_argument(
        "--speed",
        default="400",
        help="speed reference [rpm]: a number, steps t:v,... (t in s) or a CSV of time [s], speed [rpm]",
    )
    p.add_argument(
        "--load", default="5", help="load torque [N.m], opposing the rotation: a number, steps t:v,... or a CSV"
    )
    p.add_argument(
        "--stop-time",
        type=positive("seconds"),
        default=None,
        help="simulated time [s]; when not given 12 electrical periods at the initial speed, at least 0.2 s",
    )
    p.add_argument("--step", type=positive("seconds"), default=1e-4, help="communication step [s] (10 kHz)")
    p.add_argument("--plant", type=Path, default=DEFAULT_PLANT, help="the plant FMU (without --connections)")
    p.add_argument(
        "--controller", type=Path, default=DEFAULT_CONTROLLER, help="the controller FMU (without --connections)"
    )
    p.add_argument("--connections", type=Path, help="a TOML/JSON connection map instead of the default wiring")
    p.add_argument(
        "--coupling",
        choices=["jacobi", "gauss-seidel"],
        default=None,
        help="jacobi: the one-period delay of a real drive; gauss-seidel: ideal, no delay (default: the "
        "map's, else jacobi)",
    )
    p.add_argument(
        "--pwm",
        choices=["carrier", "average"],
        default="carrier",
        help="the plant's converter: 10 kHz carrier with exact edges, or the average voltage",
    )
    p.add_argument(
        "--speed-mode",
        choices=["free", "held"],
        default="free",
        help="free: the mechanics integrate the torque; held: a dynamometer holds the reference speed",
    )
    p.add_argument(
        "--control-mode",
        choices=["speed", "torque"],
        default="speed",
        help="speed: the PI speed loop makes T_ref; torque: T_ref = the load value",
    )
    p.add_argument(
        "--no-operating-point",
        action="store_true",
        help="start from standstill with the speed integrator at 0, not at the operating point",
    )
    p.add_argument("--decimation", type=positive("steps", integer=True), default=1, help="record every n-th step")
    p.add_argument(
        "--kernel",
        choices=["native", "python"],
        default=None,
        help="what steps the co-simulation: the native C kernel or the Python loop, bit-identical results "
        "(default: native when it loads here, else python, said in a note)",
    )
    p.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="FMU.VAR=VALUE",
        help="a parameter or start value of an FMU of the run, repeatable, e.g. plant.U_dc=280",
    )
    p.add_argument("--output", type=Path, default=Path("results"), help="folder for the CSVs and figures")
    p.add_argument(
        "--plot",
        choices=["overview", "steady", "both"],
        default=None,
        help="the figures to write: the whole run (drive_overview.png), two electrical periods of the "
        "steady state (drive.png), or both; when not given, steady for a constant operating point, "
        "overview when the speed or load changes",
    )
    p.add_argument(
        "--window",
        type=window_span,
        default=None,
        metavar="T0:T1",
        help="the figures of merit over the whole electrical periods inside [T0, T1] s (at least 4) instead "
        "of those after the first 30 %% of the run",
    )
    p.add_argument("--no-plot", action="store_true", help="write no figure")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--isolate",
        action="store_true",
        help="run the FMUs in a child process: if one crashes (a segmentation fault), what was recorded until "
        "then is still written and the message names the FMU and the time (Linux, macOS)",
    )
    p.add_argument(
        "--allow-unit-mismatch",
        action="store_true",
        help="run connections whose units differ in dimension or cannot be checked, unconverted (noted)",
    )
    p.add_argument(
        "--ssp",
        type=Path,
        help="run an SSP 1.0 archive (srm-cosim export-ssp writes one): its FMUs, connections, start values "
        "and default experiment instead of the default wiring and scenario",
    )
    p.add_argument(
        "--parameter-set",
        metavar="NAME",
        help="with --ssp: the parameter set (.ssv in the archive) to apply over the SSD's bindings, e.g. ditc_800rpm",
    )
    return p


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


def cmd_run_ssp(args: argparse.Namespace) -> int:

    clash = sorted(f"--{d.replace('_', '-')}" for d in given_options(args.argv) if d in SSP_SUPPLIES)
    if clash:
        raise MapError(
            f"--ssp {args.ssp}: {', '.join(clash)} cannot be given with --ssp, the SSP sets it "
            "(choose a --parameter-set, or --set FMU.VAR=VALUE)"
        )
    output_folder(args.output)
    system = read_ssp(args.ssp, args.parameter_set)
    cmap = system.cmap
    sets = parse_sets(args.sets)
    check_sets(sets, {name: model_description(spec.path) for name, spec in cmap.fmus.items()})
    scenario = scenario_of(system, args.stop_time)
    try:
        run = run_drive(
            scenario,
            cmap=cmap,
            coupling=args.coupling,
            overrides=sets,
            decimation=args.decimation,
            progress=False if args.quiet else None,
            allow_unit_mismatch=args.allow_unit_mismatch,
            apply_scenario=False,
            kernel=args.kernel,
        )
    except SimulationError as exc:
        written = exc.result.write_csv(args.output)
        print(f"srm-cosim: {exc}", file=sys.stderr)
        print(f"srm-cosim: kept what was recorded until then: {', '.join(map(str, written))}", file=sys.stderr)
        return 1
    print(f"{args.ssp}" + (f", parameter set {system.applied}" if system.applied else ", the SSD's bindings"))
    print(format_figures(run))
    for note in run.result.notes:
        print(f"note: {note}")
    written = run.result.write_csv(args.output)
    if not args.no_plot:
        written += plot_run(run, args.output, args.plot)
    print("wrote " + ", ".join(map(str, written)))
    return 0


def _has_parameter(md: ModelDescription, name: str) -> bool:
    return any(v.name == name and v.causality == "parameter" for v in md.modelVariables)


def cmd_run(args: argparse.Namespace) -> int:

    if args.ssp is not None:
        return cmd_run_ssp(args)
    if args.parameter_set is not None:
        raise MapError(f"--parameter-set {args.parameter_set}: only with --ssp FILE.ssp")
    speed = Profile.parse(args.speed, "--speed")
    load = Profile.parse(args.load, "--load")
    check_operating_point(speed, load)
    cmap = load_map(args.connections) if args.connections else default_map(args.plant, args.controller)
    check_map_conflicts(cmap, given_options(args.argv))
    output_folder(args.output)
    descriptions = {name: model_description(spec.path) for name, spec in cmap.fmus.items()}
    sets = parse_sets(args.sets)
    check_sets(sets, descriptions)
    controller_name = cmap.fmu_of("controller")
    controller = descriptions.get(controller_name) if controller_name is not None else None
    if args.method is not None and controller is None:
        raise MapError(
            f"--method {METHOD_NAMES[args.method].lower()}: no controller role in the map to select it on "
            '([roles] controller = "<FMU>")'
        )
    if args.method is not None and controller is not None and not _has_parameter(controller, "method"):
        raise MapError(
            f"--method {METHOD_NAMES[args.method].lower()}: the controller ({controller.modelName}) has no "
            "'method' parameter to select"
        )
    stop = args.stop_time
    if stop is None:
        geometry = machine_geometry(cmap)
        if geometry is None:
            raise MapError(
                "--stop-time: none of the FMUs ships machine data to derive the run length from; "
                "give --stop-time in seconds"
            )
        stop = run_length(speed.initial(), geometry, args.step)
    if args.window is not None:
        check_window(args.window, stop, args.decimation)
    scenario = Scenario(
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
    try:
        run = run_drive(
            scenario,
            plant=args.plant,
            controller=args.controller,
            cmap=cmap,
            coupling=args.coupling,
            overrides=sets,
            decimation=args.decimation,
            progress=False if args.quiet else None,
            allow_unit_mismatch=args.allow_unit_mismatch,
            window=args.window,
            kernel=args.kernel,
            isolate=args.isolate,
        )
    except WindowError as exc:
        raise UserError(f"--window {args.window[0]:g}:{args.window[1]:g}: {exc.reason}") from None
    except SimulationError as exc:
        written = exc.result.write_csv(args.output)
        print(f"srm-cosim: {exc}", file=sys.stderr)
        print(f"srm-cosim: kept what was recorded until then: {', '.join(map(str, written))}", file=sys.stderr)
        return 1
    print(format_figures(run))
    for note in run.result.notes:
        print(f"note: {note}")
    written = run.result.write_csv(args.output)
    if not args.no_plot:
        written += plot_run(run, args.output, args.plot)
    print("wrote " + ", ".join(map(str, written)))
    return 0
