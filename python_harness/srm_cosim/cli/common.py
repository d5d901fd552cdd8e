"""What every command shares: one-line parse errors, the results folder, option types, the
options of where runs go (a Dask cluster or here), and `declare`, which adds a table of option
declarations to a parser."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from srm_cosim.cosim.connections import MapError


def output_folder(folder: Path, option: str = "--output") -> Path:
    """The folder results go to, made before a run rather than after it (a long run is not lost)."""
    if folder.exists() and not folder.is_dir():
        raise MapError(f"{option} {folder}: is a file, expected a folder for the results")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MapError(f"{option} {folder}: cannot make the folder ({exc.strerror})") from None
    return folder


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every command's help: an option's default said once, where there is one to say: not after a
    help text that names its default itself, and not for None, False or an empty list (an option
    that is off or empty unless given)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if "default" in text.lower() or not action.option_strings or default is argparse.SUPPRESS:
            return text
        if default is None or default is False or (isinstance(default, (list, tuple)) and not default):
            return text
        return f"{text} (default: %(default)s)"


class Subcommands(argparse._SubParsersAction):
    """The subcommands' action: each command's parser gets HelpFormatter, and its one-line help as
    its description when it declares none (so `srm-cosim X --help` says what X does)."""

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        kwargs["formatter_class"] = HelpFormatter
        if kwargs.get("description") is None and kwargs.get("help"):
            kwargs["description"] = kwargs["help"]
        return super().add_parser(name, **kwargs)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: `srm-cosim run: argument --step: expected ...` and exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message}\n")


#: one option of a command: its flags and argparse's keyword arguments
Option = tuple[tuple[str, ...], dict[str, Any]]


def declare(parser: argparse.ArgumentParser, options: Sequence[Option]) -> argparse.ArgumentParser:
    """Adds the options of a declaration table to a parser, in the table's order."""
    for flags, settings in options:
        parser.add_argument(*flags, **settings)
    return parser


def positive(unit: str, integer: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number > 0 (a whole one if integer); unit for the message."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number of {unit} > 0, got '{text}'") from None
        if not (math.isfinite(value) and value > 0) or (integer and not value.is_integer()):
            kind = "a whole number" if integer else "a number"
            raise argparse.ArgumentTypeError(f"expected {kind} of {unit} > 0, got '{text}'")
        return int(value) if integer else value

    parse.__name__ = f"positive {unit}"  # argparse names the type in its messages
    return parse


def window_span(text: str) -> tuple[float, float]:
    """An argparse type: `T0:T1` in seconds, finite, 0 <= T0 < T1 (check_window takes the rest)."""
    first, colon, last = text.partition(":")
    try:
        t0, t1 = float(first), float(last)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T0:T1 in seconds, e.g. 0.1:0.3, got '{text}'") from None
    if not colon or not (math.isfinite(t0) and math.isfinite(t1)):
        raise argparse.ArgumentTypeError(f"expected T0:T1 in seconds, e.g. 0.1:0.3, got '{text}'")
    if not 0 <= t0 < t1:
        raise argparse.ArgumentTypeError(f"expected 0 <= T0 < T1, got '{text}'")
    return t0, t1


def add_engine_options(p: argparse.ArgumentParser, serial_default: bool) -> None:
    """Where the runs go: this process, a local Dask cluster, or a running one."""
    p.add_argument(
        "--workers",
        type=positive("worker processes", integer=True),
        default=None,
        help="a local Dask cluster of this many single-threaded worker processes"
        + (" (default: one per core)" if not serial_default else " (default: the runs one after the other here)"),
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786"
        + (" (default: DASK_SCHEDULER_ADDRESS, else a local cluster)" if not serial_default else ""),
    )
    if not serial_default:
        p.add_argument("--serial", action="store_true", help="run the points one after the other here, no Dask")
