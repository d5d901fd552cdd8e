"""The `srm-cosim` command: a thin shell over srm_cosim's functions.

srm-cosim run [--method dptc] [--speed 400] [--load 5] [--output results] ...
srm-cosim table [--output results/table] [--machine analytic|fea|FILE ...] [--workers N | --scheduler ADDRESS]
srm-cosim sweep SPEC.toml [--output DIR] [--workers N | --scheduler ADDRESS | --serial] [--fresh]
srm-cosim info FMU
srm-cosim compare RESULT REFERENCE [--mode strict|tube] [--signals 'i[*]'] [--junit FILE]
srm-cosim reference [--update] [--output DIR]
srm-cosim reference --record NAME --output DIR [the options of run, or --ssp FILE.ssp]
srm-cosim verify [FMU ...] [--references DIR] [--mode strict|tube] [--case PATTERN] [--junit FILE]
srm-cosim export-ssp [--connections MAP] [--method dptc ...] OUT.ssp
srm-cosim run --ssp FILE.ssp [--parameter-set NAME]
srm-cosim export-fmu OUT.fmu
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from typing import Any, NamedTuple

from srm_cosim.cli.common import Parser, Subcommands
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import FmuCallError

# The exit-code contract. A user error is told by its class, never by ValueError: anything else that
# escapes a command, a plain ValueError included, is internal (exit 3). OSError is a file the user
# named that cannot be read or written.
USER_ERRORS = (UserError, OSError)


class Command(NamedTuple):
    module: str  # the cli module that declares and runs the command
    declare: str  # its function adding the command's parser (it may add a sibling's too)
    run: str  # its function running the command
    help: str  # the one line `srm-cosim --help` shows; the module's parser says the same (tested)


#: the commands, in --help order. Only the module of the command given is imported: the others'
#: dependencies (scipy's optimizers, matplotlib, Dask) cost up to a second of start-up, for nothing.
COMMANDS: dict[str, Command] = {
    "run": Command(
        "srm_cosim.cli.run", "add_run_parser", "cmd_run", "co-simulate one scenario and print its figures of merit"
    ),
    "table": Command(
        "srm_cosim.cli.table",
        "add_table_parser",
        "cmd_table",
        "reproduce the paper's comparison: 4 methods x 200/400/800 rpm at 5 N.m",
    ),
    "sweep": Command(
        "srm_cosim.cli.sweep",
        "add_sweep_parser",
        "cmd_sweep",
        "run a sweep of operating points and parameters (a TOML spec) on Dask; one row per point",
    ),
    "study": Command(
        "srm_cosim.cli.study",
        "add_study_parser",
        "cmd_study",
        "the paper study: protocol, best angles, copper-loss bound, sweeps, mismatch (docs/study.md)",
    ),
    "info": Command(
        "srm_cosim.cli.info", "add_info_parser", "cmd_info", "show an FMU's variables as the connection map sees them"
    ),
    "compare": Command(
        "srm_cosim.cli.traces",
        "add_compare_parser",
        "cmd_compare",
        "compare result traces with reference traces (CSV files or folders, FMPy layout)",
    ),
    "reference": Command(
        "srm_cosim.cli.traces",
        "add_reference_parsers",
        "cmd_reference",
        "list the reference cases, regenerate the shipped ones (--update) or record one from any map (--record)",
    ),
    "verify": Command(
        "srm_cosim.cli.traces",
        "add_reference_parsers",
        "cmd_verify",
        "run the reference cases (shipped, or a folder's) on FMUs and compare with the references",
    ),
    "fmus": Command(
        "srm_cosim.cli.info",
        "add_fmus_parser",
        "cmd_fmus",
        "where our FMUs are (dist/ of a checkout, or those installed with the package)",
    ),
    "export-ssp": Command(
        "srm_cosim.cli.export",
        "add_export_parsers",
        "cmd_export_ssp",
        "write the drive (default map, or a connection map) as an SSP 1.0 archive with a parameter set "
        "per method and operating point of the paper's table",
    ),
    "export-fmu": Command(
        "srm_cosim.cli.export",
        "add_export_parsers",
        "cmd_export_fmu",
        "build one FMI 2.0 Co-Simulation FMU of plant plus controller (fmu_manipulation_toolbox container)",
    ),
}


def _command_in(argv: list[str]) -> str | None:
    """The command argv names: its first word that is not an option (--debug is the only one)."""
    return next((token for token in argv if not token.startswith("-")), None)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The command's parser. The command argv names (all of them when argv is None) gets its whole
    parser, declared by its module; the others a line of help, which is all `srm-cosim --help` shows."""
    parser = Parser(prog="srm-cosim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    parser.register("action", "parsers", Subcommands)
    sub = parser.add_subparsers(dest="command", required=True)
    given = set(COMMANDS) if argv is None else {_command_in(argv)}
    # a module's declare function may declare a sibling too (reference and verify, the two exports)
    declared = {(c.module, c.declare) for name, c in COMMANDS.items() if name in given}
    for name, command in COMMANDS.items():
        if name in sub.choices:
            continue  # declared with its sibling
        if (command.module, command.declare) in declared:
            getattr(importlib.import_module(command.module), command.declare)(sub)
        else:
            sub.add_parser(name, help=command.help)
    return parser


def _runner(name: str) -> Any:
    command = COMMANDS[name]
    return getattr(importlib.import_module(command.module), command.run)


def main(argv: list[str] | None = None) -> int:
    """Exit codes: 0 done, 1 a run or comparison failed (what was recorded is kept), 2 the input
    cannot be used (one line on stderr names it), 3 an internal error (--debug shows where)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(argv).parse_args(argv)
    args.argv = argv
    warnings.formatwarning = lambda message, category, *a, **k: f"srm-cosim: warning: {message}\n"
    try:
        return _runner(args.command)(args)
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
