"""The progress bar of a drive run (tqdm), for the master's `progress` hook."""

from __future__ import annotations

from typing import Any

from srm_cosim.cosim.master import ProgressFactory

LONG_RUN_STEPS = 50_000  # a run this long shows its bar unless told not to


class _Hidden:
    """No bar: what a run that shows none is given (tqdm itself is not imported for it)."""

    def update(self, steps: int) -> None:
        pass

    def close(self) -> None:
        pass


def step_bar(show: bool | None) -> ProgressFactory:
    """A factory of progress bars over a run's steps: shown when `show`, or (None) for runs of
    LONG_RUN_STEPS steps or more."""

    def bar(steps: int) -> Any:
        if not (show if show is not None else steps >= LONG_RUN_STEPS):
            return _Hidden()
        from tqdm import tqdm  # only for a bar shown: its import is 25 ms of every `srm-cosim run`'s start

        return tqdm(total=steps, unit="step", mininterval=0.5, leave=False)

    return bar
