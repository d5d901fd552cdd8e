"""The co-simulation master: couples FMI 2.0 CS FMUs at a fixed step through a connection map.

It is three parts, after libcosim's split (docs/master.md): the system structure (system.py:
the wiring and row layout, built once from the map), the fixed-step algorithm (algorithm.py:
one coupling step for Jacobi, one for Gauss-Seidel) and the observer (observer.py: the rows
the FMUs record into). This module validates, instantiates, applies the scenario's inputs
between runs of steps, and hands back a Result, also when an FMU fails."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from .algorithm import ALGORITHMS
from .connections import COUPLINGS, ConnectionMap, MapError, validate
from .fmu import Fmu, FmuCallError, RealBuffer, model_description
from .observer import Observer
from .results import Result
from .system import SystemStructure, build_structure, recorded_outputs

CHUNK = 2000  # steps between progress updates (and the longest run of steps without a Python check)


class SimulationError(RuntimeError):
    """An FMU failed during the run; `result` holds everything recorded until then."""

    def __init__(self, message: str, result: Result):
        super().__init__(message)
        self.result = result


@dataclass
class InputSignal:
    """A scenario-driven input: a constant or one value per step (applied over [t_k, t_k+h])."""

    fmu: str
    variable: str
    values: float | np.ndarray


@dataclass
class _Driven:
    """The scenario inputs of one FMU: their per-step values and the steps where they change."""

    member: int
    buffer: RealBuffer
    table: np.ndarray
    changes: frozenset[int]


def step_count(start_time: float, stop_time: float, h: float) -> int:
    """The number of steps of h from start to stop; refuses a stop time off the grid."""
    n = int(round((stop_time - start_time) / h))
    if n < 1 or abs(start_time + n * h - stop_time) > 1e-9 * max(1.0, abs(stop_time)):
        raise ValueError(f"stop time {stop_time} s is not start time {start_time} s plus a whole number of {h} s steps")
    return n


class Master:
    """Parameters:
    cmap        the connection map (validated here against the model descriptions)
    coupling    "jacobi" or "gauss-seidel" (default: the map's, else jacobi)
    step_size   the communication step [s] (default: the map's, else 1e-4)
    record      per FMU, the outputs to record (default: every output)
    decimation  record every n-th communication point
    inputs      scenario-driven inputs
    overrides   extra parameters per FMU, applied over the map's
    progress    show a progress bar (default: for runs of 50,000 steps or more)
    allow_unit_mismatch  run connections whose units differ in dimension or cannot be checked,
                unconverted and with a note, instead of refusing the map
    """

    def __init__(
        self,
        cmap: ConnectionMap,
        *,
        coupling: str | None = None,
        step_size: float | None = None,
        record: Mapping[str, Sequence[str]] | None = None,
        decimation: int = 1,
        inputs: Sequence[InputSignal] = (),
        overrides: Mapping[str, Mapping[str, Any]] | None = None,
        progress: bool | None = None,
        allow_unit_mismatch: bool = False,
    ):
        self.cmap = cmap
        self.coupling = coupling or cmap.coupling or "jacobi"
        if self.coupling not in COUPLINGS:
            raise MapError(f"coupling: expected one of {COUPLINGS}, got {self.coupling!r}")
        self.step_size = step_size or cmap.step_size or 1e-4
        if not (self.step_size > 0 and math.isfinite(self.step_size)):
            raise ValueError(f"step size must be a positive number of seconds, got {self.step_size}")
        if decimation < 1:
            raise ValueError(f"decimation must be >= 1, got {decimation}")
        self.decimation = decimation
        self.inputs = list(inputs)
        self.progress = progress
        self.overrides = overrides or {}
        for name, spec in cmap.fmus.items():
            if not spec.path.is_file():
                raise MapError(f"fmus.{name}.path: FMU '{spec.path}' does not exist")
        self.descriptions = {n: model_description(s.path) for n, s in cmap.fmus.items()}
        self._check_inputs()
        checked = validate(
            cmap, self.descriptions, {(s.fmu, s.variable) for s in self.inputs}, allow_unit_mismatch=allow_unit_mismatch
        )
        self.notes, self.conversions = checked.notes, checked.conversions
        self.order = list(cmap.fmus) if self.coupling == "jacobi" else list(cmap.order or cmap.fmus)
        self.recorded = recorded_outputs(self.descriptions, record)
        self.structure: SystemStructure = build_structure(
            cmap, self.descriptions, self.order, self.recorded, self.conversions
        )
        self.allocate: Any = np.zeros  # the observer's matrices (isolate.py puts them in shared memory)

    def _check_inputs(self) -> None:
        for s in self.inputs:
            if s.fmu not in self.descriptions:
                raise MapError(f"scenario input {s.fmu}.{s.variable}: no FMU named '{s.fmu}' in the map")
            var = {v.name: v for v in self.descriptions[s.fmu].modelVariables}.get(s.variable)
            if var is None or var.causality != "input" or var.type != "Real":
                raise MapError(f"scenario input {s.fmu}.{s.variable}: expected a Real input of {s.fmu}")

    # ------------------------------------------------------------------ set-up
    def _instantiate(self, start_time: float, stop_time: float) -> list[Fmu]:
        """Every FMU instantiated and initialized, in stepping order; all freed if one fails."""
        fmus: list[Fmu] = []
        try:
            for name in self.order:
                spec = self.cmap.fmus[name]
                fmu = Fmu(spec.path, name)
                fmus.append(fmu)
                start_inputs = {s.variable: float(np.atleast_1d(s.values)[0]) for s in self.inputs if s.fmu == name}
                fmu.initialize(
                    # what the caller sets by name wins over the map's values; a driven input
                    # starts at its first scenario value
                    {**spec.parameters, **spec.inputs, **self.overrides.get(name, {}), **start_inputs},
                    start_time,
                    stop_time,
                )
        except BaseException:
            for fmu in fmus:
                fmu.close()
            raise
        return fmus

    def _driven(self, n: int, fmus: list[Fmu]) -> list[_Driven]:
        """Per FMU, the scenario inputs that change during the run (constant ones were set as start
        values at initialization)."""
        driven = []
        for position, name in enumerate(self.order):
            signals = [s for s in self.inputs if s.fmu == name]
            if not signals:
                continue
            table = np.empty((n, len(signals)))
            for j, s in enumerate(signals):
                values = np.asarray(s.values, dtype=float)
                if values.ndim > 0 and len(values) < n:
                    raise ValueError(f"scenario input {name}.{s.variable}: {len(values)} values for {n} steps")
                table[:, j] = values if values.ndim == 0 else values[:n]
                if not np.all(np.isfinite(table[:, j])):
                    raise ValueError(f"scenario input {name}.{s.variable}: values must be finite")
            changes = np.flatnonzero(np.any(np.diff(table, axis=0) != 0.0, axis=1)) + 1
            if len(changes):
                buffer = fmus[position].real_buffer([s.variable for s in signals])
                driven.append(_Driven(position, buffer, table, frozenset(changes.tolist())))
        return driven

    @staticmethod
    def _chunks(n: int, driven: list[_Driven]) -> Iterator[tuple[int, int]]:
        """Runs of steps [k0, k1) that end at every input change and every CHUNK steps."""
        bounds = {n, *range(CHUNK, n, CHUNK)}
        for d in driven:
            bounds.update(d.changes)
        k0 = 0
        for k1 in sorted(bounds):
            yield k0, k1
            k0 = k1

    # ------------------------------------------------------------------ run
    def run(self, stop_time: float, start_time: float = 0.0) -> Result:
        h = self.step_size
        n = step_count(start_time, stop_time, h)
        fmus = self._instantiate(start_time, stop_time)
        observer = Observer(self.structure, n, self.decimation, self.allocate)
        algorithm = ALGORITHMS[self.coupling](fmus, self.structure, observer, start_time, h)
        show = self.progress if self.progress is not None else n >= 50_000
        bar = tqdm(total=n, unit="step", disable=not show, mininterval=0.5, leave=False)
        failure = None
        try:
            driven = self._driven(n, fmus)
            algorithm.start()
            for k0, k1 in self._chunks(n, driven):
                for d in driven:
                    if k0 in d.changes:
                        d.buffer.values[:] = d.table[k0]
                        fmus[d.member].write(d.buffer)
                algorithm.advance(k0, k1)
                bar.update(k1 - k0)
        except FmuCallError as exc:
            failure = str(exc)
        finally:
            bar.close()
            for fmu in fmus:
                fmu.close()
        completed = algorithm.completed
        time = start_time + observer.kept_points(completed) * h  # the same t0 + k*h as the steps
        result = Result(time, observer.signals(completed), self.coupling, h, failure, list(self.notes))
        if failure:
            raise SimulationError(f"co-simulation stopped: {failure}", result)
        return result
