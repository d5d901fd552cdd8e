"""The summary plots of a sweep: a figure of merit over a pair of axes as a heat map, or as
lines (one per value of the second axis, or one line). Failed points are gaps (grey cells).
plot_sweep_result draws every [[plot]] of a sweep's spec from its result (what `srm-cosim sweep`
does after run_sweep, which returns the table and draws nothing)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.sweep.points import FIGURE_UNITS
from srm_cosim.sweep.run import SweepResult
from srm_cosim.sweep.spec import PlotSpec, SweepSpec


def _label(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _value(row: dict[str, Any], figure: str) -> float:
    v = row.get(figure)
    return float(v) if row.get("status") == "ok" and isinstance(v, (int, float)) else math.nan


def _luminance(rgba: Sequence[float]) -> float:
    """The relative luminance of a colour (WCAG 2), 0 black .. 1 white."""
    linear = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgba[:3]]
    return 0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]


def annotation_colour(cell: Sequence[float]) -> str:
    """Black or white, whichever contrasts more with the cell's colour."""
    light = _luminance(cell)
    return "black" if (light + 0.05) / 0.05 >= 1.05 / (light + 0.05) else "white"


def _heatmap(fig: Any, ax: Any, grid: np.ndarray, xs: list[Any], ys: list[Any], label: str, cmap: Any) -> None:
    """The grid as cells with a colour bar; each value written in the colour that reads on its cell."""
    image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap)
    fig.colorbar(image, ax=ax, label=label)
    ax.set_xticks(range(len(xs)), [_label(v) for v in xs], rotation=45 if len(xs) > 8 else 0)
    ax.set_yticks(range(len(ys)), [_label(v) for v in ys])
    if len(xs) * len(ys) > 64:
        return
    for (j, i), v in np.ndenumerate(grid):
        cell = cmap.get_bad() if math.isnan(v) else cmap(image.norm(v))
        text = "failed" if math.isnan(v) else f"{v:.3g}"
        ax.text(i, j, text, ha="center", va="center", fontsize=8, color=annotation_colour(cell))


def plot_sweep_result(result: SweepResult, folder: Path | None = None) -> list[Path]:
    """Every plot the spec names ([[plot]]), drawn from the result's table into `folder` (default:
    the spec's output folder, beside sweep.csv); returns the files written."""
    folder = result.spec.output if folder is None else folder
    table = result.table()
    return [plot_sweep(result.spec, table, plot, folder / plot.file_name) for plot in result.spec.plots]


def plot_sweep(spec: SweepSpec, table: Sequence[dict[str, Any]], plot: PlotSpec, path: Path) -> Path:
    """One plot of a sweep's table (SweepResult.table()) as the spec's [[plot]] says, written to path."""
    fig = sweep_figure(spec, table, plot)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return path


def sweep_figure(spec: SweepSpec, table: Sequence[dict[str, Any]], plot: PlotSpec) -> Any:
    """The Figure of one [[plot]]: axes labelled with their units, the fixed values in the title
    with theirs, a heat map's values in the colour that reads on each cell."""
    rows = [r for r in table if all(r.get(k) == v for k, v in plot.where.items())]
    xs = list(dict.fromkeys(spec.axis_values(plot.x)))
    ys = list(dict.fromkeys(spec.axis_values(plot.y))) if plot.y else [None]
    grid = np.full((len(ys), len(xs)), math.nan)
    for r in rows:
        if r[plot.x] in xs and (plot.y is None or r[plot.y] in ys):
            grid[ys.index(r[plot.y]) if plot.y else 0, xs.index(r[plot.x])] = _value(r, plot.figure)
    unit = FIGURE_UNITS.get(plot.figure, "")
    label = f"{plot.figure} [{unit}]" if unit else plot.figure
    # matplotlib (about half a second to import) only when a figure is drawn: a run with --no-plot,
    # or a command that draws nothing, does not pay for it
    import matplotlib
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4.5), constrained_layout=True)
    ax = fig.add_subplot()
    if plot.kind == "heatmap":
        _heatmap(fig, ax, grid, xs, ys, label, matplotlib.colormaps["viridis"].with_extremes(bad="0.8"))
        ax.set_ylabel(spec.axis_label(plot.y) if plot.y else "")
    else:
        positions = xs if _numeric(xs) else list(range(len(xs)))
        for j, y in enumerate(ys):
            ax.plot(positions, grid[j], marker="o", label=None if plot.y is None else spec.value_label(plot.y, y))
        if not _numeric(xs):
            ax.set_xticks(positions, [_label(v) for v in xs])
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if plot.y is not None:
            ax.legend(fontsize=8)
    ax.set_xlabel(spec.axis_label(plot.x))
    fixed = ", ".join(spec.value_label(k, v) for k, v in plot.where.items())
    ax.set_title(
        f"{plot.figure} over {plot.x}" + (f" and {plot.y}" if plot.y else "") + (f" ({fixed})" if fixed else "")
    )
    return fig
