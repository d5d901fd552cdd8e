"""The command line: one module per command group; the exit-code contract lives in app."""

from srm_cosim.cli.app import main

__all__ = ["main"]
