"""`srm-cosim sweep SPEC.toml`: the spec checked (--dry-run lists its points), run on the engine
(sweep.run_sweep, which writes the table), then its plots drawn (report.sweep). Exit codes: 0
every point ran, 1 some point failed, 2 the spec cannot be used, 130 interrupted."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from srm_cosim.cli.common import add_engine_options, output_folder
from srm_cosim.errors import UserError
from srm_cosim.report.sweep import plot_sweep_result
from srm_cosim.sweep.run import SweepStopped, describe, run_sweep
from srm_cosim.sweep.spec import SweepSpec, load_spec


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
    if args.serial and (args.workers or args.scheduler):
        raise UserError("--serial: runs here, without --workers or --scheduler")
    if args.workers and args.scheduler:
        raise UserError("--workers: a local cluster; with --scheduler the cluster's workers run the points")
    spec = load_spec(args.spec, args.output)
    if args.dry_run:
        return _list_points(args.spec, spec)
    output_folder(spec.output)
    try:
        result = run_sweep(
            spec,
            scheduler=args.scheduler,
            workers=args.workers,
            serial=args.serial,
            fresh=args.fresh,
            progress=not args.quiet,
        )
    except SweepStopped as stop:
        print(f"srm-cosim: interrupted: {describe(stop.result)}; run again to continue", file=sys.stderr)
        print("wrote " + ", ".join(map(str, stop.result.written)), file=sys.stderr)
        return 130
    written = result.written + ([] if args.no_plot else plot_sweep_result(result))
    print(describe(result))
    for row in result.rows:
        if row.status != "ok":
            values = ", ".join(f"{n} = {v}" for n, v in row.values.items())
            print(f"failed: point {row.index} ({values}): {row.outcome.message}")
    print("wrote " + ", ".join(map(str, written)))
    return 1 if any(row.status != "ok" for row in result.rows) else 0


def _list_points(path: Path, spec: SweepSpec) -> int:
    points = spec.points()
    print(f"{path}: {len(points)} points over {', '.join(spec.names) or 'no axis'}")
    for k, point in enumerate(points):
        values = ", ".join(f"{n} = {v}" for n, v in point.values.items())
        print(f"  {k}: {values}  ({point.scenario.stop_time:g} s)")
    return 0
