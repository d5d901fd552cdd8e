"""The `srm-cosim` command: a thin shell over srm_cosim's functions.

srm-cosim run [--method dptc] [--speed 400] [--load 5] [--output results] ...
srm-cosim table [--output results/table] [--machine analytic|fea|FILE ...] [--workers N | --scheduler ADDRESS]
srm-cosim sweep SPEC.toml [--output DIR] [--workers N | --scheduler ADDRESS | --serial] [--fresh]
srm-cosim info FMU
srm-cosim compare RESULT REFERENCE [--mode strict|tube] [--signals 'i[*]'] [--junit FILE]
srm-cosim reference [--update] [--output DIR]
srm-cosim verify [FMU ...] [--mode strict|tube] [--case PATTERN] [--junit FILE]
srm-cosim export-ssp [--connections MAP] [--method dptc ...] OUT.ssp
srm-cosim run --ssp FILE.ssp [--parameter-set NAME]
srm-cosim export-fmu OUT.fmu
"""

from __future__ import annotations

import argparse
import sys
import warnings
from functools import partial
from pathlib import Path
from typing import Any, NoReturn

from fmpy.model_description import ModelDescription

from srm_cosim.cli.study import add_study_parser, cmd_study
from srm_cosim.cosim.connections import ConnectionMap, MapError, load_map
from srm_cosim.cosim.master import SimulationError
from srm_cosim.drive.options import (
    add_engine_options,
    check_sets,
    check_window,
    method_number,
    parse_sets,
    positive,
    window_span,
)
from srm_cosim.drive.scenario import (
    DEFAULT_CONTROLLER,
    DEFAULT_PLANT,
    METHOD_NAMES,
    METHODS,
    Profile,
    ProfileError,
    Scenario,
    check_operating_point,
    default_map,
)
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import FmuCallError, FmuFileError, model_description
from srm_cosim.machine.geometry import GeometryError
from srm_cosim.traces.compare import CompareInputError

USER_ERRORS = (MapError, ProfileError, GeometryError, CompareInputError, FmuFileError, OSError, ValueError)

# What each scenario option sets on the FMUs of the roles: a map that sets the same itself would
# silently win over the option (or half of it: --speed also sets the plant's start speed).
OPTION_TARGETS = {
    "method": (("controller", "method"),),
    "speed": (("controller", "omega_ref"), ("plant", "omega_set"), ("plant", "omega_0")),
    "load": (("plant", "T_load"), ("controller", "T_ref_in"), ("controller", "T_ref_0")),
    "pwm": (("plant", "pwm_mode"),),
    "speed_mode": (("plant", "speed_mode"),),
    "control_mode": (("controller", "control_mode"),),
}


def output_folder(folder: Path, option: str = "--output") -> Path:
    """The folder results go to, made before a run rather than after it (a long run is not lost)."""
    if folder.exists() and not folder.is_dir():
        raise MapError(f"{option} {folder}: is a file, expected a folder for the results")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MapError(f"{option} {folder}: cannot make the folder ({exc.strerror})") from None
    return folder


def check_map_conflicts(cmap: ConnectionMap, given: set[str]) -> None:
    """An option given on the command line that the map sets too is refused, naming the entry."""
    for option in sorted(given & set(OPTION_TARGETS)):
        for role, variable in OPTION_TARGETS[option]:
            fmu = cmap.fmu_of(role)
            spec = cmap.fmus.get(fmu) if fmu else None
            for section, values in (("parameters", spec.parameters), ("inputs", spec.inputs)) if spec else ():
                if variable in values:
                    raise MapError(
                        f"--{option.replace('_', '-')}: the map sets {fmu}.{variable} = {values[variable]} "
                        f"([fmus.{fmu}.{section}]); give it in one place, the option or the map"
                    )


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: `srm-cosim run: argument --step: expected ...` and exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message}\n")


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
    _, run = _parsers()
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
    from srm_cosim.drive.run import plot_run, run_drive
    from srm_cosim.drive.summary import format_figures
    from srm_cosim.interop.ssp import read_ssp, scenario_of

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


def add_export_parsers(sub: Any) -> None:
    e = sub.add_parser(
        "export-ssp",
        help="write the drive (default map, or a connection map) as an SSP 1.0 archive with a parameter set "
        "per method and operating point of the paper's table",
    )
    e.add_argument("output", type=Path, metavar="OUT.ssp")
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
        help="the methods to offer sets for (default: all four); the SSD binds the first at 400 rpm",
    )
    f = sub.add_parser(
        "export-fmu",
        help="build one FMI 2.0 Co-Simulation FMU of plant plus controller (fmu_manipulation_toolbox container)",
    )
    f.add_argument("output", type=Path, metavar="OUT.fmu")
    f.add_argument("--plant", type=Path, default=DEFAULT_PLANT, help="the plant FMU")
    f.add_argument("--controller", type=Path, default=DEFAULT_CONTROLLER, help="the controller FMU")


def cmd_export_ssp(args: argparse.Namespace) -> int:
    from srm_cosim.interop.ssp import export_drive_ssp

    cmap = load_map(args.connections) if args.connections else default_map(args.plant, args.controller)
    path, sets = export_drive_ssp(args.output, cmap, args.methods)
    print(
        f"wrote {path}: {len(cmap.fmus)} FMUs, {len(cmap.connections)} connections, {len(sets)} parameter sets "
        f"({', '.join(s.name for s in sets)}); the SSD binds {sets[0].name}"
    )
    return 0


def cmd_export_fmu(args: argparse.Namespace) -> int:
    from srm_cosim.interop.drive_fmu import build_drive_fmu

    path = build_drive_fmu(args.output, args.plant, args.controller)
    print(f"wrote {path}")
    return 0


def _has_parameter(md: ModelDescription, name: str) -> bool:
    return any(v.name == name and v.causality == "parameter" for v in md.modelVariables)


def cmd_run(args: argparse.Namespace) -> int:
    from srm_cosim.drive.run import WindowError, machine_geometry, plot_run, run_drive, run_length
    from srm_cosim.drive.summary import format_figures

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


def add_compare_parser(sub: Any) -> None:
    c = sub.add_parser(
        "compare",
        help="compare result traces with reference traces (CSV files or folders, FMPy layout)",
        description="Exit code 0: every signal within tolerance; 1: some signal is not; 2: unusable input. "
        "Tolerances come from the reference's X_ref.opt (docs/reference-traces.md).",
    )
    c.add_argument("result", type=Path, help="a result CSV, or a folder of them (X.csv or X_out.csv)")
    c.add_argument("reference", type=Path, help="a reference CSV (X_ref.csv), or a folder of them")
    c.add_argument(
        "--mode",
        choices=["strict", "tube"],
        default="strict",
        help="strict: same time grid, atol/rtol (same build); tube: bands in time and value "
        "(another compiler, platform or importer). Default strict",
    )
    c.add_argument(
        "--signals",
        nargs="+",
        metavar="PATTERN",
        help="only these signals; * and ? are wildcards, brackets are literal, e.g. 'i[*]'",
    )
    c.add_argument("--junit", type=Path, metavar="FILE", help="write a JUnit XML report, a test case per signal")
    c.add_argument(
        "--plots",
        type=Path,
        metavar="DIR",
        help="where to write a PNG per failing signal (default: compare-failures/ beside the result)",
    )
    c.add_argument("--no-plots", action="store_true", help="write no PNGs")
    c.add_argument("--failed-only", action="store_true", help="list only the failing signals")


def cmd_compare(args: argparse.Namespace) -> int:
    from srm_cosim.traces.compare import compare_paths
    from srm_cosim.traces.report import failure_lines, format_table, plot_failures, write_junit

    reports = compare_paths(args.result, args.reference, args.mode, args.signals)
    print(format_table(reports, failed_only=args.failed_only))
    for note in (n for r in reports for n in r.notes):
        print(f"note: {note}")
    if args.junit:
        print(f"wrote {write_junit(reports, args.junit)}")
    failed = [r for r in reports if not r.passed]
    for line in failure_lines(reports):
        print(f"srm-cosim: {line}", file=sys.stderr)
    if failed and not args.no_plots:
        folder = args.plots or (args.result if args.result.is_dir() else args.result.parent) / "compare-failures"
        figures = plot_failures(failed, folder)
        if figures:
            print(f"wrote {len(figures)} figure(s) of the failing signals to {folder}")
    return 1 if failed else 0


def add_reference_parsers(sub: Any) -> None:
    r = sub.add_parser(
        "reference",
        help="list the shipped reference cases, or regenerate them all from the current FMUs (--update)",
    )
    r.add_argument("--update", action="store_true", help="regenerate every case (deterministic: same FMUs, same bytes)")
    r.add_argument("--output", type=Path, default=None, help="where to write (default: the package's references/)")
    r.add_argument("--plant", type=Path, default=DEFAULT_PLANT)
    r.add_argument("--controller", type=Path, default=DEFAULT_CONTROLLER)
    v = sub.add_parser(
        "verify",
        help="run the shipped reference cases on FMUs (default: ours) and compare with the references",
        description="Exit code 0: every case passes; 1: some case fails; 2: unusable input. A given FMU takes "
        "the plant or controller role of a case when it declares that role's inputs and recorded outputs; "
        "closed-loop cases run ours in the other role.",
    )
    v.add_argument(
        "fmus", nargs="*", type=Path, metavar="FMU", help="FMUs to verify (default: dist/ or SRM_COSIM_FMU_DIR)"
    )
    v.add_argument(
        "--mode",
        choices=["strict", "tube"],
        default="strict",
        help="strict (default): the same build and platform; tube: another compiler or platform",
    )
    v.add_argument("--references", type=Path, default=None, help="a folder of cases (default: the shipped ones)")
    v.add_argument("--case", metavar="PATTERN", help="only the cases whose name matches, e.g. 'drive/*' or 'dptc_*'")
    v.add_argument("--junit", type=Path, metavar="FILE", help="write a JUnit XML report, a test case per signal")


def cmd_reference(args: argparse.Namespace) -> int:
    from srm_cosim.traces.store import REFERENCES, find_cases, update

    out = args.output or REFERENCES
    if args.update:
        written, unchanged, removed = update(out, args.plant, args.controller)
        print(f"reference: {written} file(s) written, {unchanged} unchanged, {removed} removed in {out}")
        return 0
    for case in find_cases(out):
        files = ", ".join(p.name for p in sorted(case.folder.iterdir()))
        print(f"{case.name}: {files}")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from srm_cosim.traces.report import write_junit
    from srm_cosim.traces.store import REFERENCES
    from srm_cosim.traces.verify import junit_reports, outcome_line, summary, verify

    outcomes = verify(args.fmus, args.references or REFERENCES, args.mode, args.case)
    for outcome in outcomes:
        print(outcome_line(outcome))
    print(summary(outcomes, args.mode))
    if args.junit:
        print(f"wrote {write_junit(junit_reports(outcomes, args.mode), args.junit)}")
    return 0 if all(o.passed for o in outcomes) else 1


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


def add_sweep_parser(sub: Any) -> None:
    s = sub.add_parser(
        "sweep",
        help="run a sweep of operating points and parameters (a TOML spec) on Dask; one row per point",
        description="Exit code 0: every point ran; 1: some point failed (its row says why); 2: the spec cannot "
        "be used; 130: interrupted (what is done is kept: run again to continue). See docs/sweep.md.",
    )
    s.add_argument("spec", type=Path, help="the sweep spec, a TOML file")
    s.add_argument(
        "--output", type=Path, default=None, help="folder for the table, plots and cache (default: the spec's)"
    )
    add_engine_options(s, serial_default=False)
    s.add_argument("--fresh", action="store_true", help="ignore (and clear) the cache of finished points")
    s.add_argument("--dry-run", action="store_true", help="check the spec and list the points; run nothing")
    s.add_argument("--no-plot", action="store_true", help="write no plots")
    s.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_sweep(args: argparse.Namespace) -> int:
    from srm_cosim.sweep.spec import SweepStopped, describe, load_spec, run_sweep

    if args.serial and (args.workers or args.scheduler):
        raise UserError("--serial: runs here, without --workers or --scheduler")
    if args.workers and args.scheduler:
        raise UserError("--workers: a local cluster; with --scheduler the cluster's workers run the points")
    spec = load_spec(args.spec, args.output)
    if args.dry_run:
        points = spec.points()
        print(f"{args.spec}: {len(points)} points over {', '.join(spec.names) or 'no axis'}")
        for k, point in enumerate(points):
            values = ", ".join(f"{n} = {v}" for n, v in point.values.items())
            print(f"  {k}: {values}  ({point.scenario.stop_time:g} s)")
        return 0
    output_folder(spec.output)
    try:
        result = run_sweep(
            spec,
            scheduler=args.scheduler,
            workers=args.workers,
            serial=args.serial,
            fresh=args.fresh,
            progress=not args.quiet,
            plots=not args.no_plot,
        )
    except SweepStopped as stop:
        print(f"srm-cosim: interrupted: {describe(stop.result)}; run again to continue", file=sys.stderr)
        print("wrote " + ", ".join(map(str, stop.result.written)), file=sys.stderr)
        return 130
    print(describe(result))
    for row in result.rows:
        if row.status != "ok":
            values = ", ".join(f"{n} = {v}" for n, v in row.values.items())
            print(f"failed: point {row.index} ({values}): {row.outcome.message}")
    print("wrote " + ", ".join(map(str, result.written)))
    return 1 if any(row.status != "ok" for row in result.rows) else 0


def add_fmus_parser(sub: Any) -> None:
    f = sub.add_parser("fmus", help="where our FMUs are (dist/ of a checkout, or those installed with the package)")
    f.add_argument("--copy-to", type=Path, metavar="DIR", help="copy SRMPlant.fmu and DPTCController.fmu into DIR")


def cmd_fmus(args: argparse.Namespace) -> int:
    import shutil

    from srm_cosim.locations import MODELS, fmu_path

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


def build_parser() -> argparse.ArgumentParser:
    return _parsers()[0]


def _parsers() -> tuple[argparse.ArgumentParser, argparse.ArgumentParser]:
    """The command's parser and its `run` subparser."""
    parser = Parser(prog="srm-cosim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True)
    run = add_run_parser(sub)
    add_table_parser(sub)
    add_sweep_parser(sub)
    add_study_parser(sub, DEFAULT_PLANT, DEFAULT_CONTROLLER)
    i = sub.add_parser("info", help="show an FMU's variables as the connection map sees them")
    i.add_argument("fmu", type=Path)
    add_compare_parser(sub)
    add_reference_parsers(sub)
    add_fmus_parser(sub)
    add_export_parsers(sub)
    return parser, run


COMMANDS = {
    "run": cmd_run,
    "table": cmd_table,
    "sweep": cmd_sweep,
    "study": cmd_study,
    "info": cmd_info,
    "compare": cmd_compare,
    "reference": cmd_reference,
    "verify": cmd_verify,
    "fmus": cmd_fmus,
    "export-ssp": cmd_export_ssp,
    "export-fmu": cmd_export_fmu,
}


def main(argv: list[str] | None = None) -> int:
    """Exit codes: 0 done, 1 a run or comparison failed (what was recorded is kept), 2 the input
    cannot be used (one line on stderr names it), 3 an internal error (--debug shows where)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    warnings.formatwarning = lambda message, category, *a, **k: f"srm-cosim: warning: {message}\n"
    try:
        return COMMANDS[args.command](args)
    except BrokenPipeError:  # (an OSError, so first) the reader went away (srm-cosim ... | head): nothing left to say
        sys.stderr.close()
        return 0
    except FmuCallError as exc:
        if args.debug:
            raise
        print(f"srm-cosim: {exc.brief}", file=sys.stderr)
        return 2
    except USER_ERRORS as exc:
        if args.debug:
            raise
        print(f"srm-cosim: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("srm-cosim: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        print(
            f"srm-cosim: internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback, and "
            "please report it)",
            file=sys.stderr,
        )
        return 3


if __name__ == "__main__":
    sys.exit(main())
