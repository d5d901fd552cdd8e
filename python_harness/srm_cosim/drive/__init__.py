"""The SRM drive on the master: scenario, set-up, run, figures of merit, the summary as text, the
drive's option rules and the paper's operating point."""

from __future__ import annotations

from typing import Any

from srm_cosim import _compat


def __getattr__(name: str) -> Any:
    # srm_cosim.drive was a module until 0.1: its names are srm_cosim.drive.run's now (kept for one release)
    return _compat.forward(__name__, ("srm_cosim.drive.run", "srm_cosim.report.run"), name)
