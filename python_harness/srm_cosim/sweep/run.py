"""`srm-cosim sweep` as a function: run_sweep runs a spec's points on the engine and writes its
table (and the traces asked for, which the cache keeps); it returns the rows as a SweepResult.
It draws no plots: those are report.sweep's (plot_sweep_result), which the command calls."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from srm_cosim.sweep.cache import PointCache
from srm_cosim.sweep.cluster import require_dask
from srm_cosim.sweep.engine import Engine, Stats, SweepInterrupted
from srm_cosim.sweep.points import Row
from srm_cosim.sweep.spec import SpecError, SweepSpec, load_spec
from srm_cosim.sweep.table import write_table


@dataclass
class SweepResult:
    spec: SweepSpec
    rows: list[Row]
    stats: Stats
    wall_s: float
    written: list[Path]  # the files written: the table (the plots too, once report.sweep drew them)
    interrupted: bool = False

    def table(self) -> list[dict[str, Any]]:
        return [row.record(self.spec.figures) for row in self.rows]


class SweepStopped(KeyboardInterrupt):
    """Ctrl-C: `result` has the rows finished (and written) until then."""

    def __init__(self, result: SweepResult):
        super().__init__("interrupted")
        self.result = result


def run_sweep(
    spec: SweepSpec | str | Path,
    *,
    output: Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    client: Any = None,
    fresh: bool = False,
    progress: bool = True,
    on_row: Callable[[Row], None] | None = None,
    say: Callable[[str], None] | None = None,
    plots: bool | None = None,
) -> SweepResult:
    """Runs a sweep (a spec, or a spec file) and writes its table (sweep.csv; sweep.parquet when
    pyarrow is there) and the traces asked for; returns the rows. The plots the spec names are
    srm_cosim.report.sweep.plot_sweep_result(result)'s. Ctrl-C writes the table of the points
    finished so far and raises SweepStopped (a KeyboardInterrupt); a rerun continues.
    plots: ignored, kept for one release (run_sweep drew the plots until srm-cosim 0.1)."""
    if plots is not None:
        warnings.warn(
            "run_sweep(plots=...) is ignored: run_sweep draws no plots now; "
            "srm_cosim.report.sweep.plot_sweep_result(result) draws them",
            DeprecationWarning,
            stacklevel=2,
        )
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec, output)
    elif output is not None:
        spec = replace(spec, output=output)
    if not serial and client is None:
        require_dask()  # before the output folder is made or the cache cleared
    out = spec.output
    if out.exists() and not out.is_dir():
        raise SpecError(f"output {out}: is a file, expected a folder for the results")
    out.mkdir(parents=True, exist_ok=True)
    cache = PointCache(spec.cache or out / "cache")
    if fresh:
        cache.clear()
    points = spec.points()
    start = time.perf_counter()
    with Engine(scheduler=scheduler, workers=workers, serial=serial, client=client, progress=progress, say=say) as e:
        try:
            rows = e.run(spec.base, points, cache=cache, on_row=on_row)
            interrupted = False
        except SweepInterrupted as exc:
            rows, interrupted = exc.rows, True
        stats = e.stats
    result = SweepResult(spec, rows, stats, time.perf_counter() - start, [], interrupted)
    result.written = write_table(result.table(), out / "sweep")
    if interrupted:
        raise SweepStopped(result)
    return result


def describe(result: SweepResult) -> str:
    """One line: how many points, ok and failed, run now and from the cache, in how long."""
    s, total = result.stats, len(result.spec.points()) if result.interrupted else len(result.rows)
    failed = sum(row.status != "ok" for row in result.rows)
    done = len(result.rows)
    head = f"{done} of {total} points" if result.interrupted else f"{done} points"
    return (
        f"{head}: {done - failed} ok, {failed} failed ({s.ran} run now, {s.reused} from the cache) "
        f"in {result.wall_s:.1f} s"
    )
