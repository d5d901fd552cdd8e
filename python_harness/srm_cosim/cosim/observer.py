"""The observer: the recording matrices the FMUs write their outputs into (zero copy), one row per
recorded communication point, every `decimation`-th point and the last one (the stop time, also
when the decimation does not divide the number of steps); and the signals read back out.

The rows double as the coupling buffers: an FMU's inputs are read from the row of the point they
belong to. With decimation, a point that is not kept goes to one of two scratch rows (alternating,
so the rows of t_k and t_k+1 never coincide); Integer outputs are never inputs and need one."""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

import numpy as np

from srm_cosim.cosim.system import SystemStructure
from srm_cosim.errors import UserError

DOUBLE = ctypes.sizeof(ctypes.c_double)
INT32 = ctypes.sizeof(ctypes.c_int32)


def step_count(start_time: float, stop_time: float, h: float) -> int:
    """The number of steps of h from start to stop; refuses a stop time off the grid."""
    n = int(round((stop_time - start_time) / h))
    if n < 1 or abs(start_time + n * h - stop_time) > 1e-9 * max(1.0, abs(stop_time)):
        raise UserError(f"stop time {stop_time} s is not start time {start_time} s plus a whole number of {h} s steps")
    return n


class Observer:
    """Parameters: the system's row layout, the number of steps, record every n-th point, and
    what allocates the two matrices (shape, dtype) -> zeroed array (isolate.py: shared memory)."""

    def __init__(
        self,
        structure: SystemStructure,
        steps: int,
        decimation: int = 1,
        allocate: Callable[[tuple[int, int], Any], np.ndarray] = np.zeros,
    ):
        if decimation < 1:
            raise UserError(f"decimation must be >= 1, got {decimation}")
        self.structure = structure
        self.decimation = decimation
        self.steps = steps
        self.rows = steps // decimation + 1 + (1 if steps % decimation else 0)
        self.real = allocate((self.rows + 2, max(structure.width, 1)), np.float64)
        self.integer = allocate((self.rows + 1, max(structure.int_width, 1)), np.int32)
        self._real_row = self.real.shape[1] * DOUBLE
        self._int_row = self.integer.shape[1] * INT32
        self._real_base = self.real.ctypes.data  # the arrays are never reallocated
        self._int_base = self.integer.ctypes.data

    def _row(self, k: int) -> tuple[int, int]:
        if k % self.decimation == 0:
            return k // self.decimation, k // self.decimation
        if k == self.steps:  # the stop time, off the decimation grid: the last row
            return self.rows - 1, self.rows - 1
        return self.rows + k % 2, self.rows

    def addresses(self, k0: int, k1: int) -> tuple[list[int], list[int]]:
        """The Real and Integer row addresses of the points k0..k1 (both included)."""
        if k1 - k0 < 32:  # a short run of steps (an input that changes at every step): no numpy set-up
            rows = [self._row(k) for k in range(k0, k1 + 1)]
            return (
                [self._real_base + r * self._real_row for r, _ in rows],
                [self._int_base + i * self._int_row for _, i in rows],
            )
        k = np.arange(k0, k1 + 1)
        d = self.decimation
        kept = k % d == 0
        last = (k == self.steps) & ~kept
        real_row = np.where(kept, k // d, np.where(last, self.rows - 1, self.rows + k % 2))
        int_row = np.where(kept, k // d, np.where(last, self.rows - 1, self.rows))
        real = self._real_base + real_row * self._real_row
        integer = self._int_base + int_row * self._int_row
        return real.tolist(), integer.tolist()

    def kept_points(self, completed: int) -> np.ndarray:
        """The step indices k of the rows that hold data when the points 0..completed are computed
        (none when completed is -1: not even the start point is complete)."""
        points = np.arange(0, completed + 1, self.decimation)
        return np.append(points, completed) if completed == self.steps and completed % self.decimation else points

    def kept_between(self, k0: int, k1: int) -> tuple[slice, np.ndarray]:
        """The rows (consecutive: a slice) and step indices of the kept points k0..k1 (both included)."""
        d = self.decimation
        points = np.arange(-(-k0 // d) * d, k1 + 1, d)
        if k1 == self.steps and self.steps % d and k0 <= k1:
            points = np.append(points, k1)  # the stop time, off the grid: the last row, right after
        if not len(points):
            return slice(0, 0), points
        first = int(points[0]) // d
        return slice(first, first + len(points)), points

    def recorded_rows(self, completed: int) -> int:
        """How many rows hold data when the points 0..completed have been computed."""
        return len(self.kept_points(completed))

    def signals(self, completed: int) -> dict[str, dict[str, np.ndarray]]:
        """Per FMU, its recorded outputs at the kept points up to `completed` (copies)."""
        n = self.recorded_rows(completed)
        real, integer = self.real[:n], self.integer[:n]
        return {
            m.name: {
                **{name: real[:, column].copy() for name, column in m.recorded},
                **{name: integer[:, column].astype(float) for name, column in m.int_recorded},
            }
            for m in self.structure.members
        }
