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
from pathlib import Path

from srm_cosim.cli.common import Parser
from srm_cosim.cli.export import add_export_parsers, cmd_export_fmu, cmd_export_ssp
from srm_cosim.cli.info import add_fmus_parser, cmd_fmus, cmd_info
from srm_cosim.cli.run import add_run_parser, cmd_run
from srm_cosim.cli.study import add_study_parser, cmd_study
from srm_cosim.cli.sweep import add_sweep_parser, cmd_sweep
from srm_cosim.cli.table import add_table_parser, cmd_table
from srm_cosim.cli.traces import add_compare_parser, add_reference_parsers, cmd_compare, cmd_reference, cmd_verify
from srm_cosim.drive.scenario import DEFAULT_CONTROLLER, DEFAULT_PLANT
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import FmuCallError

# The exit-code contract. A user error is told by its class, never by ValueError: anything else that
# escapes a command, a plain ValueError included, is internal (exit 3). OSError is a file the user
# named that cannot be read or written.
USER_ERRORS = (UserError, OSError)


def build_parser() -> argparse.ArgumentParser:
    """The command's parser: one subparser per command, each declared by its command's module."""
    parser = Parser(prog="srm-cosim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True)
    add_run_parser(sub)
    add_table_parser(sub)
    add_sweep_parser(sub)
    add_study_parser(sub, DEFAULT_PLANT, DEFAULT_CONTROLLER)
    i = sub.add_parser("info", help="show an FMU's variables as the connection map sees them")
    i.add_argument("fmu", type=Path)
    add_compare_parser(sub)
    add_reference_parsers(sub)
    add_fmus_parser(sub)
    add_export_parsers(sub)
    return parser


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
