"""`srm-cosim table`: its options and command. The runs, rows and data files are srm_cosim.paper.table's;
the figures srm_cosim.report.table's; run_table and run_machine_tables put them together."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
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
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import model_description
from srm_cosim.machine.catalogue import Machine, resolve
from srm_cosim.paper.table import (
    machine_bounds,
    markdown,
    merged_overrides,
    run_all,
    table_rows,
    write_machines,
    write_table,
)
from srm_cosim.report.table import plot_speeds


def run_table(output: Path, **kwargs: Any) -> list[dict[str, Any]]:
    """The table (paper.table.run_all's keyword arguments) in `output`: table.md, table.csv and
    one figure per speed; the table printed; its rows returned."""
    runs = run_all(**kwargs)
    rows = table_rows(runs)
    written = write_table(output, rows)
    figures = plot_speeds(runs, output)
    print(markdown(rows))
    print("wrote " + ", ".join(map(str, [*written, *figures])))
    return rows


def run_machine_tables(
    output: Path, *, machines: Sequence[Machine], overrides: dict[str, dict[str, Any]] | None = None, **kwargs: Any
) -> dict[str, list[dict[str, Any]]]:
    """The table for each machine (srm-cosim table --machine ...): one machine writes to `output`
    as run_table does; several write one folder each and machines.md with them side by side."""
    if len(machines) == 1:
        return {machines[0].label: run_table(output, overrides=merged_overrides(machines[0], overrides), **kwargs)}
    labels = [m.label for m in machines]
    if len(set(labels)) != len(labels):
        raise UserError(f"--machine: each machine once, got {', '.join(labels)}")
    tables = {
        m.label: run_table(output / m.label, overrides=merged_overrides(m, overrides), **kwargs) for m in machines
    }
    plant = kwargs.get("plant", DEFAULT_PLANT)
    speeds = sorted({r["speed_rpm"] for rows in tables.values() for r in rows})
    path = write_machines(output, tables, {m.label: machine_bounds(m, plant, speeds) for m in machines})
    print(path.read_text())
    print(f"wrote {path}")
    return tables


def cmd_table(args: argparse.Namespace) -> int:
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
