"""The `srm-cosim` command: a thin shell over srm_cosim's functions.

srm-cosim run [--method dptc] [--speed 400] [--load 5] [--output results] ...
srm-cosim table [--output results/table]
srm-cosim info FMU
srm-cosim compare RESULT REFERENCE [--mode strict|tube] [--signals 'i[*]'] [--junit FILE]
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

from .connections import MapError, load_map
from .fmu import FmuCallError
from .geometry import GeometryError
from .master import SimulationError
from .scenario import DEFAULT_CONTROLLER, DEFAULT_PLANT, METHODS, Profile, ProfileError, Scenario, default_map


def parse_value(text: str) -> int | float | bool | str:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def parse_sets(items: list[str]) -> dict[str, dict[str, Any]]:
    """--set FMU.var=value, repeatable."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise MapError(f"--set {item}: expected <fmu>.<variable>=<value>")
        key, value = item.split("=", 1)
        fmu, var = key.split(".", 1)
        out.setdefault(fmu, {})[var] = parse_value(value)
    return out


def method_number(text: str) -> int:
    key = text.lower()
    if key in METHODS:
        return METHODS[key]
    if key.isdigit() and int(key) in METHODS.values():
        return int(key)
    raise argparse.ArgumentTypeError(f"unknown method '{text}': expected one of {', '.join(METHODS)} or 1..4")


def add_run_parser(sub: Any) -> None:
    p = sub.add_parser("run", help="co-simulate one scenario and print its figures of merit")
    p.add_argument("--method", type=method_number, default=4, help="ditc, fcs-mptc, pwm-ditc or dptc (default)")
    p.add_argument("--speed", default="400", help="speed reference [rpm]: a number, steps t:v,... or a CSV")
    p.add_argument("--load", default="5", help="load torque [N.m]: a number, steps t:v,... or a CSV")
    p.add_argument("--stop-time", type=float, default=None, help="[s] (default: 12 electrical periods, >= 0.2 s)")
    p.add_argument("--step", type=float, default=1e-4, help="communication step [s] (default 1e-4, 10 kHz)")
    p.add_argument("--plant", type=Path, default=DEFAULT_PLANT)
    p.add_argument("--controller", type=Path, default=DEFAULT_CONTROLLER)
    p.add_argument("--connections", type=Path, help="a TOML/JSON connection map instead of the default wiring")
    p.add_argument("--coupling", choices=["jacobi", "gauss-seidel"], default=None)
    p.add_argument("--pwm", choices=["carrier", "average"], default="carrier")
    p.add_argument("--speed-mode", choices=["free", "held"], default="free")
    p.add_argument("--control-mode", choices=["speed", "torque"], default="speed")
    p.add_argument("--no-operating-point", action="store_true", help="start from standstill, integrator at 0")
    p.add_argument("--decimation", type=int, default=1, help="record every n-th step")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="FMU.VAR=VALUE")
    p.add_argument("--output", type=Path, default=Path("results"))
    p.add_argument("--plot", dest="plot", action="store_true", default=True)
    p.add_argument("--no-plot", dest="plot", action="store_false")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--allow-unit-mismatch",
        action="store_true",
        help="run connections whose units differ in dimension or cannot be checked, unconverted (noted)",
    )


def cmd_run(args: argparse.Namespace) -> int:
    from .drive import format_figures, machine_geometry, plot_run, run_drive, run_length

    speed = Profile.parse(args.speed, "--speed")
    load = Profile.parse(args.load, "--load")
    cmap = load_map(args.connections) if args.connections else None
    stop = args.stop_time
    if not stop:
        geometry = machine_geometry(cmap or default_map(args.plant, args.controller))
        if geometry is None:
            raise MapError(
                "--stop-time: none of the FMUs ships machine data to derive the run length from; "
                "give --stop-time in seconds"
            )
        stop = run_length(speed.initial(), geometry, args.step)
    scenario = Scenario(
        method=args.method,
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
            overrides=parse_sets(args.sets),
            decimation=args.decimation,
            progress=False if args.quiet else None,
            allow_unit_mismatch=args.allow_unit_mismatch,
        )
    except SimulationError as exc:
        written = exc.result.write_csv(args.output)
        print(f"srm-cosim: {exc}", file=sys.stderr)
        print(f"srm-cosim: kept what was recorded until then: {', '.join(map(str, written))}", file=sys.stderr)
        return 1
    print(format_figures(run))
    for note in run.result.notes:
        print(f"note: {note}")
    written = run.result.write_csv(args.output)
    figure = plot_run(run, args.output / "drive.png") if args.plot else None
    if figure is not None:
        written.append(figure)
    print("wrote " + ", ".join(map(str, written)))
    return 0


def cmd_table(args: argparse.Namespace) -> int:
    from .comparison import run_table

    run_table(
        args.output,
        plant=args.plant,
        controller=args.controller,
        speeds=args.speeds,
        methods=args.methods,
        stop_periods=args.periods,
        progress=not args.quiet,
        overrides=parse_sets(args.sets),
    )
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from fmpy import read_model_description

    if not Path(args.fmu).is_file():
        raise FileNotFoundError(f"FMU '{args.fmu}' does not exist")
    md = read_model_description(str(args.fmu))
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
    from .compare import compare_paths
    from .compare_report import failure_lines, format_table, plot_failures, write_junit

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="srm-cosim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    add_run_parser(sub)
    t = sub.add_parser("table", help="reproduce the paper's comparison: 4 methods x 200/400/800 rpm at 5 N.m")
    t.add_argument("--output", type=Path, default=Path("results") / "table")
    t.add_argument("--plant", type=Path, default=DEFAULT_PLANT)
    t.add_argument("--controller", type=Path, default=DEFAULT_CONTROLLER)
    t.add_argument("--speeds", type=float, nargs="+", default=[200.0, 400.0, 800.0])
    t.add_argument("--methods", type=method_number, nargs="+", default=[1, 2, 3, 4])
    t.add_argument("--periods", type=int, default=12, help="electrical periods simulated per run")
    t.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="FMU.VAR=VALUE",
        help="a parameter for every run, e.g. controller.theta_on=0",
    )
    t.add_argument("--quiet", action="store_true")
    i = sub.add_parser("info", help="show an FMU's variables as the connection map sees them")
    i.add_argument("fmu", type=Path)
    add_compare_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    warnings.formatwarning = lambda message, category, *a, **k: f"srm-cosim: warning: {message}\n"
    try:
        commands = {"run": cmd_run, "table": cmd_table, "info": cmd_info, "compare": cmd_compare}
        return commands[args.command](args)
    except (MapError, ProfileError, GeometryError, FileNotFoundError, FmuCallError, ValueError) as exc:
        print(f"srm-cosim: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
