"""The finiteness guard of the master's outputs (docs/master.md, "Misbehaving FMUs"): after each
run of steps, the Real outputs the master read from the FMUs (connected and recorded: the columns
their fmi2GetReal wrote into the rows) checked for NaN and Inf, at the boundary where they leave
the FMU that made them."""

from __future__ import annotations

import numpy as np

from srm_cosim.cosim.system import SystemStructure


class NonFiniteOutput(RuntimeError):
    """An FMU's output is NaN or Inf at a recorded point (nonfinite = "stop")."""

    def __init__(self, fmu: str, variable: str, value: float, time: float, point: int):
        super().__init__(
            f"{fmu}: output {variable} is {value!r} at t = {time:.9g} s (nonfinite = stop: "
            "the FMU made it; the rows before it are kept)"
        )
        self.fmu, self.variable, self.point = fmu, variable, point


class FiniteGuard:
    """The Real columns each FMU writes (its connected and recorded outputs), with their names;
    `check` looks at the recorded rows of a run of steps: every point, or with decimation d
    every d-th (the points in between are not kept, so not checked)."""

    def __init__(self, structure: SystemStructure, names: dict[str, dict[int, str]], mode: str):
        self.mode = mode
        self.columns: list[int] = []
        self.labels: list[tuple[str, str]] = []
        for m in structure.members:
            for j, vr in enumerate(m.output_vrs):
                self.columns.append(m.column + j)
                self.labels.append((m.name, names[m.name].get(vr, f"vr {vr}")))
        self.index = np.array(self.columns, dtype=np.intp)
        # the span of the columns, one slice: a whole row when the FMUs write every column (the fast
        # path; a column in it that no FMU writes only sends a block to the exact look)
        self.span = slice(min(self.columns), max(self.columns) + 1) if self.columns else slice(0, 0)
        self.warned: set[int] = set()
        self.notes: list[str] = []

    def check(self, rows: np.ndarray, points: np.ndarray, t0: float, h: float) -> None:
        """rows: the recorded rows of `points` (step indices). Raises NonFiniteOutput for the
        first non-finite output when stopping; notes each variable's first one when warning."""
        if not len(self.columns) or not len(points) or np.isfinite(rows[:, self.span]).all():
            return None
        block = rows[:, self.index]
        finite = np.isfinite(block)
        if finite.all():
            return None
        bad_rows, bad_columns = np.nonzero(~finite)
        if self.mode == "stop":
            first = int(bad_rows[0])
            column = int(bad_columns[0])
            fmu, variable = self.labels[column]
            point = int(points[first])
            raise NonFiniteOutput(fmu, variable, float(block[first, column]), t0 + point * h, point)
        for row, column in zip(bad_rows.tolist(), bad_columns.tolist()):
            if column not in self.warned:
                self.warned.add(column)
                fmu, variable = self.labels[column]
                value, t = float(block[row, column]), t0 + int(points[row]) * h
                self.notes.append(
                    f"{fmu}: output {variable} is {value!r} at t = {t:.9g} s (nonfinite = warn: noted once)"
                )
        return None
