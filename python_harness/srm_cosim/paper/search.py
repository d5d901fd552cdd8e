"""The paper study's angle searches: each method at its own best angles. A grid, then a bounded
scalar search (theta_on) or Nelder-Mead (DITC's theta_on and theta_off), then a polish to a
local minimum at 0.25 deg; only runs that hold their operating point are candidates."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from srm_cosim.drive.operating_point import LOAD
from srm_cosim.paper.bound import operating_torque
from srm_cosim.paper.study import DEG, RunCache, StudyPoint

HOLD = 0.01  # a run holds its operating point: T_avg and the speed within 1 % of the target
POLISH_STEP = 0.25 * DEG


def holds_operating_point(row: dict[str, Any], load: float = LOAD) -> bool:
    """Whether a run made the operating point it was asked for (the speed loop kept the speed and
    the torque is load + friction); a run that did not is no candidate of a search and no test of
    the copper-loss bound, which is for that torque."""
    T = operating_torque(row["speed_rpm"], load)
    return abs(row["T_avg"] / T - 1.0) <= HOLD and abs(row["speed_error_rpm"]) <= HOLD * row["speed_rpm"]


def score(row: dict[str, Any], objective: str, load: float = LOAD) -> float:
    """The search objective of a run: its figure, or +inf when it does not hold the operating point."""
    return float(row[objective]) if holds_operating_point(row, load) else math.inf


@dataclass
class SearchResult:
    variant: str
    speed_rpm: float
    best: dict[str, float]  # parameter -> value (rad)
    row: dict
    grid: list[tuple[dict[str, float], float]] = field(default_factory=list)  # (parameters, I_cu)
    evaluations: int = 0


def polish(f: Callable[[float], float], x: float, step: float, lower: float = -math.inf, limit: int = 40) -> float:
    """The last stage of a search: move by +-step while a neighbour is strictly better, so the
    result is a local minimum at that resolution (the objective of a sampled-data simulation
    is not smooth at the 1e-5 A level, which a bounded scalar search can stop short of)."""
    for _ in range(limit):
        here = f(x)
        candidates = [(f(x + d), x + d) for d in (-step, step) if x + d >= lower]
        value, best = min(candidates)
        if not value < here:
            return x
        x = best
    return x


def search_theta_on(
    cache: RunCache,
    variant: str,
    speed: float,
    grid: Sequence[float],
    extra: dict[str, Any] | None = None,
    objective: str = "I_cu",
    xatol: float = 0.02 * DEG,
) -> SearchResult:
    extra = extra or {}

    def point(theta_on: float) -> StudyPoint:
        return StudyPoint.of(variant, speed, tag="search", theta_on=round(float(theta_on), 12), **extra)

    load = cache.config.load
    rows = cache.get(point(t) for t in grid)
    values = [score(r, objective, load) for r in rows]
    k = int(np.argmin(values))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    before = len(cache.rows)

    def f(t: float) -> float:
        return score(cache.one(point(t)), objective, load)

    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    best_t = float(res.x) if res.fun <= values[k] else float(grid[k])
    best_t = polish(f, best_t, POLISH_STEP, lower=0.0)
    best_row = cache.one(point(best_t))
    return SearchResult(
        variant,
        speed,
        {"theta_on": best_t, **extra},
        best_row,
        [({"theta_on": t}, v) for t, v in zip(grid, values)],
        len(grid) + len(cache.rows) - before,
    )


def _ditc_at_off(f: Callable[[np.ndarray], float], off: float, on: float) -> float:
    return f(np.array([on, off]))


def _ditc_at_on(f: Callable[[np.ndarray], float], on: float, off: float) -> float:
    return f(np.array([on, off]))


def _ditc_point(speed: float, on: float, off: float) -> StudyPoint:
    return StudyPoint.of("DITC", speed, tag="search", theta_on=round(float(on), 12), theta_off=round(float(off), 12))


def _nelder_mead_then_polish(
    f: Callable[[np.ndarray], float], start: tuple[float, float], start_value: float, steps: tuple[float, float]
) -> tuple[float, float]:
    """DITC's (theta_on, theta_off) from a grid cell: Nelder-Mead, then a coordinate polish as for
    theta_on."""
    x0 = np.array(start)
    simplex = np.array([x0, x0 + [steps[0] / 2, 0.0], x0 + [0.0, steps[1] / 2]])
    res = minimize(
        f,
        x0,
        method="Nelder-Mead",
        options={"initial_simplex": simplex, "xatol": 0.02 * DEG, "fatol": 1e-5, "maxfev": 40},
    )
    best = (float(res.x[0]), float(res.x[1])) if res.fun <= start_value else start
    for _ in range(10):
        on = polish(partial(_ditc_at_off, f, best[1]), best[0], POLISH_STEP, lower=0.0)
        off = polish(partial(_ditc_at_on, f, on), best[1], POLISH_STEP)
        if (on, off) == best:
            break
        best = (on, off)
    return best


def search_ditc(
    cache: RunCache, speed: float, on_grid: Sequence[float], off_grid: Sequence[float], objective: str = "I_cu"
) -> SearchResult:
    """DITC's theta_on and theta_off: the grid, then Nelder-Mead from its best cell."""
    load = cache.config.load
    cells = [(on, off) for on in on_grid for off in off_grid]
    rows = cache.get(_ditc_point(speed, *c) for c in cells)
    values = [score(r, objective, load) for r in rows]
    k = int(np.argmin(values))
    before = len(cache.rows)
    step_on = (on_grid[1] - on_grid[0]) if len(on_grid) > 1 else DEG
    step_off = (off_grid[1] - off_grid[0]) if len(off_grid) > 1 else DEG

    def f(v: np.ndarray) -> float:
        on, off = float(v[0]), float(v[1])
        if not (0.0 <= on < 22.5 * DEG and on < off <= on + 30 * DEG):
            return math.inf
        return score(cache.one(_ditc_point(speed, on, off)), objective, load)

    best = _nelder_mead_then_polish(f, cells[k], values[k], (step_on, step_off))
    return SearchResult(
        "DITC",
        speed,
        {"theta_on": best[0], "theta_off": best[1]},
        cache.one(_ditc_point(speed, *best)),
        [({"theta_on": c[0], "theta_off": c[1]}, v) for c, v in zip(cells, values)],
        len(cells) + len(cache.rows) - before,
    )


def neighbours(
    cache: RunCache, result: SearchResult, delta: float = 0.25 * DEG, objective: str = "I_cu"
) -> list[tuple[dict, float]]:
    """The objective at the found best with each angle moved by +-delta (inside its range)."""
    out = []
    for name in [n for n in ("theta_on", "theta_off") if n in result.best]:
        for sign in (-1, 1):
            moved = dict(result.best)
            moved[name] = result.best[name] + sign * delta
            if moved["theta_on"] < 0.0:
                continue
            extra = {k: v for k, v in moved.items() if k not in ("theta_on", "theta_off")}
            angles = {k: round(float(v), 12) for k, v in moved.items() if k in ("theta_on", "theta_off")}
            controller = tuple(sorted({**extra, **angles}.items()))
            point = StudyPoint(result.variant, result.speed_rpm, controller, (), "search")
            out.append((moved, score(cache.one(point), objective, cache.config.load)))
    return out
