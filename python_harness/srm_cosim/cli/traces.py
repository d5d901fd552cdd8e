"""srm-cosim compare, reference and verify: traces compared with references; the shipped cases
listed and regenerated, or a case recorded from any map and scenario (`reference --record`); the
cases of a folder run on FMUs and checked (docs/reference-traces.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from srm_cosim.cli.common import declare
from srm_cosim.cli.run import RUN_OPTIONS, check_ssp_options, checked_sets, given_options, scenario_from_options
from srm_cosim.cosim.connections import ConnectionMap, MapError, load_map
from srm_cosim.cosim.master import SimulationError
from srm_cosim.drive.options import check_map_conflicts
from srm_cosim.drive.scenario import Scenario, default_map
from srm_cosim.errors import UserError
from srm_cosim.interop.ssp import read_ssp, scenario_of
from srm_cosim.report.traces import plot_failures
from srm_cosim.traces.compare import compare_paths
from srm_cosim.traces.formats import format_table, notes_line, write_junit
from srm_cosim.traces.recorded import RecordedRun, record_case, use_ssp_reader
from srm_cosim.traces.store import REFERENCES, find_cases
from srm_cosim.traces.units import attach_units
from srm_cosim.traces.update import update
from srm_cosim.traces.verify import junit_reports, outcome_line, summary, verify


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

    reports = attach_units(compare_paths(args.result, args.reference, args.mode, args.signals))
    # each failing signal is said once, in the table (its row has when it first fails and its
    # worst error); nothing is repeated on stderr
    print(format_table(reports, failed_only=args.failed_only))
    note = notes_line(reports)
    if note:
        print(note)
    if args.junit:
        print(f"wrote {write_junit(reports, args.junit)}")
    failed = [r for r in reports if not r.passed]
    if failed and not args.no_plots:
        folder = args.plots or (args.result if args.result.is_dir() else args.result.parent) / "compare-failures"
        figures = plot_failures(failed, folder)
        if figures:
            print(f"wrote {len(figures)} figure(s) of the failing signals to {folder}")
    return 1 if failed else 0


# the `run` options that do not describe the run itself: where its results and figures go
NOT_RECORDED = ("--output", "--plot", "--window", "--no-plot", "--quiet", "--isolate")


def add_reference_parsers(sub: Any) -> None:
    r = sub.add_parser(
        "reference",
        help="list the reference cases, regenerate the shipped ones (--update) or record one from any map (--record)",
        description="--update regenerates the shipped cases (with --plant/--controller: from those FMUs); "
        "--record NAME --output DIR records one case from any map and scenario, with the options of "
        "`srm-cosim run`, into DIR/recorded/NAME/ (or DIR/FAMILY/NAME/), for `srm-cosim verify --references DIR`.",
    )
    r.add_argument("--update", action="store_true", help="regenerate every case (deterministic: same FMUs, same bytes)")
    r.add_argument(
        "--record",
        metavar="NAME",
        help="record a case from the run the options below describe (every output of every FMU of the map)",
    )
    r.add_argument(
        "--output",
        type=Path,
        default=None,
        help="where to write (default: the package's references/; --record: required)",
    )
    declare(r, [option for option in RUN_OPTIONS if option[0][0] not in NOT_RECORDED])
    r.set_defaults(window=None)  # the figures' window: the scenario checks of `run` read it
    v = sub.add_parser(
        "verify",
        help="run the reference cases (shipped, or a folder's) on FMUs and compare with the references",
        description="Exit code 0: every case passes; 1: some case fails; 2: unusable input. A given FMU takes "
        "the plant or controller role of a case when it declares that role's inputs and recorded outputs; "
        "closed-loop cases run ours in the other role; a case recorded with `reference --record` runs its own "
        "FMUs (the files its map names) where no given FMU takes their place.",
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
    v.add_argument(
        "--references",
        type=Path,
        default=None,
        help="a folder of cases, shipped ones or recorded (default: the shipped ones)",
    )
    v.add_argument("--case", metavar="PATTERN", help="only the cases whose name matches, e.g. 'drive/*' or 'dptc_*'")
    v.add_argument("--junit", type=Path, metavar="FILE", help="write a JUnit XML report, a test case per signal")


def open_ssp(path: Path, parameter_set: str | None, stop_time: float | None) -> tuple[ConnectionMap, Scenario]:
    """An SSP as a recorded case runs it: as `srm-cosim run --ssp` does."""
    system = read_ssp(path, parameter_set)
    return system.cmap, scenario_of(system, stop_time)


use_ssp_reader(open_ssp)  # verify runs the cases recorded from an SSP (traces cannot import interop)


def _recorded_run(args: argparse.Namespace) -> RecordedRun:
    """The run `srm-cosim run` would make of the same options, as a case records it."""
    if args.ssp is not None:
        check_ssp_options(args)
        cmap, scenario = open_ssp(args.ssp, args.parameter_set, args.stop_time)
    elif args.parameter_set is not None:
        raise MapError(f"--parameter-set {args.parameter_set}: only with --ssp FILE.ssp")
    else:
        cmap = load_map(args.connections) if args.connections else default_map(args.plant, args.controller)
        check_map_conflicts(cmap, given_options(args.argv))
        scenario = scenario_from_options(args, cmap)
    return RecordedRun(
        scenario,
        cmap,
        coupling=args.coupling or cmap.coupling or "jacobi",
        decimation=args.decimation,
        overrides=checked_sets(args, cmap),
        allow_unit_mismatch=args.allow_unit_mismatch,
        ssp=args.ssp,
        parameter_set=args.parameter_set,
    )


def cmd_record(args: argparse.Namespace) -> int:
    """reference --record NAME: the run of `srm-cosim run` with the same options, recorded as a case."""
    if args.output is None:
        raise UserError(f"--record {args.record}: give --output DIR, the folder of your cases (it is committed)")
    if args.update:
        raise UserError("--record and --update: one at a time (--update regenerates the shipped cases)")
    run = _recorded_run(args)
    try:
        case, written = record_case(args.output, args.record, run, kernel=args.kernel)
    except SimulationError as exc:
        print(f"srm-cosim: {exc}", file=sys.stderr)
        print(f"srm-cosim: the case {args.record} was not recorded", file=sys.stderr)
        return 1
    fmus = ", ".join(f"{name} {spec.path}" for name, spec in run.cmap.fmus.items())
    if args.ssp is not None:
        fmus = f"those of {args.ssp}"
    print(f"reference: recorded {case.name} in {args.output} ({len(written)} files; FMUs: {fmus})")
    print(f"  check it with: srm-cosim verify --references {args.output} --case '{case.name}'")
    return 0


def cmd_reference(args: argparse.Namespace) -> int:
    if args.record is not None:
        return cmd_record(args)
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

    outcomes = verify(args.fmus, args.references or REFERENCES, args.mode, args.case)
    for outcome in outcomes:
        print(outcome_line(outcome))
    print(summary(outcomes, args.mode))
    if args.junit:
        print(f"wrote {write_junit(junit_reports(outcomes, args.mode), args.junit)}")
    return 0 if all(o.passed for o in outcomes) else 1
