"""The command line: one module per command group; the exit-code contract lives in main."""

from srm_cosim.cli.main import main

__all__ = ["main"]
