"""TODO docstring."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import NoReturn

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


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: `srm-cosim run: argument --step: expected ...` and exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message}\n")
