"""The progress bar of a drive run (tqdm), for the master's `progress` hook."""

from __future__ import annotations

from tqdm import tqdm

from srm_cosim.cosim.master import ProgressFactory

LONG_RUN_STEPS = 50_000  # a run this long shows its bar unless told not to


def step_bar(show: bool | None) -> ProgressFactory:
    """A factory of progress bars over a run's steps: shown when `show`, or (None) for runs of
    LONG_RUN_STEPS steps or more."""

    def bar(steps: int) -> tqdm:
        shown = show if show is not None else steps >= LONG_RUN_STEPS
        return tqdm(total=steps, unit="step", disable=not shown, mininterval=0.5, leave=False)

    return bar
