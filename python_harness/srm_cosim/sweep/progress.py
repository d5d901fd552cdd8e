"""The engine's progress bar: points done of all, the number failed and the ETA (tqdm)."""

from __future__ import annotations

from typing import Any

from tqdm import tqdm


def progress_bar(total: int, done: int, desc: str, show: bool) -> Any:
    """A bar of `total` points, `done` of them already (from the cache); hidden unless `show`."""
    return tqdm(total=total, initial=done, desc=desc, unit="point", disable=not show, leave=False)
