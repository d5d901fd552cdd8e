"""The co-simulation master: couples FMI 2.0 CS FMUs at a fixed step through a connection map.

Coupling (see docs/master.md):
- "jacobi" (default): every FMU's outputs are read at t_k, then every FMU steps over [t_k, t_k+h].
  A controller's duty computed from samples at t_k reaches the plant at t_{k+1}: the one-period
  computation delay of a real drive.
- "gauss-seidel": the FMUs step in `order`; each takes its inputs from the outputs already
  advanced to t_{k+1} by the FMUs before it. Controller first: the plant uses the duty computed
  from the samples at t_k during [t_k, t_{k+1}] (ideal, no delay).

Speed: every FMU writes its outputs straight into the recording matrix (zero copy) and the
inputs of its consumers are read from there, so a step costs the FMI calls and little else.
Time is t0 + k*h, never accumulated."""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .connections import COUPLINGS, ConnectionMap, MapError, validate
from .fmu_slave import FmuCallError, FmuSlave
from .results import write_csv

DOUBLE = ctypes.sizeof(ctypes.c_double)


class SimulationError(RuntimeError):
    """An FMU failed during the run; `result` holds everything recorded until then."""

    def __init__(self, message: str, result: "Result"):
        super().__init__(message)
        self.result = result


@dataclass
class InputSignal:
    """A scenario-driven input: a constant or one value per step (applied over [t_k, t_k+h])."""
    fmu: str
    variable: str
    values: float | np.ndarray


@dataclass
class Result:
    time: np.ndarray
    signals: dict[str, dict[str, np.ndarray]]
    coupling: str
    step_size: float
    failure: str | None = None
    notes: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        fmu, var = key.split(".", 1)
        return self.signals[fmu][var]

    def of(self, fmu: str) -> dict[str, np.ndarray]:
        """One FMU's signals with `time`, in the layout the metrics and plots take."""
        return {"time": self.time, **self.signals[fmu]}

    def write_csv(self, out_dir: str | Path, prefix: str = "") -> list[Path]:
        """One CSV per FMU, FMPy layout: time first, names as in its model description."""
        return [write_csv(Path(out_dir) / f"{prefix}{fmu}.csv", self.of(fmu)) for fmu in self.signals]


@dataclass
class _Segment:
    """Inputs of one FMU fed by one source FMU: read from a contiguous block of the source's slots."""
    source: int
    offset: int               # column of the block in the recording row
    count: int
    vr: ctypes.Array


@dataclass
class _Plan:
    slave: FmuSlave
    column: int               # first column of this FMU's slots in a row
    vr_out: ctypes.Array
    n_out: int
    segments: list[_Segment]
    recorded: list[tuple[str, int]]   # (name, column)
    int_vr: ctypes.Array | None = None
    n_int: int = 0
    int_column: int = 0
    int_recorded: list[tuple[str, int]] = field(default_factory=list)


class Master:
    """Parameters:
        cmap        the connection map (validated here against the model descriptions)
        coupling    "jacobi" or "gauss-seidel" (default: the map's, else jacobi)
        step_size   the communication step [s] (default: the map's, else 1e-4)
        record      per FMU, the outputs to record (default: every Real output)
        decimation  record every n-th communication point
        inputs      scenario-driven inputs
        overrides   extra parameters per FMU, applied over the map's
    """

    def __init__(self, cmap: ConnectionMap, *, coupling: str | None = None, step_size: float | None = None,
                 record: dict[str, Sequence[str]] | None = None, decimation: int = 1,
                 inputs: Sequence[InputSignal] = (), overrides: dict[str, dict] | None = None,
                 progress: bool | None = None):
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
        from fmpy import read_model_description
        self.descriptions = {n: read_model_description(str(s.path)) for n, s in cmap.fmus.items()}
        driven = {(s.fmu, s.variable) for s in self.inputs}
        for s in self.inputs:
            if s.fmu not in self.descriptions:
                raise MapError(f"scenario input {s.fmu}.{s.variable}: no FMU named '{s.fmu}' in the map")
        self.notes = validate(cmap, self.descriptions, driven)
        for s in self.inputs:
            var = {v.name: v for v in self.descriptions[s.fmu].modelVariables}.get(s.variable)
            if var is None or var.causality != "input" or var.type != "Real":
                raise MapError(f"scenario input {s.fmu}.{s.variable}: expected a Real input of {s.fmu}")
        self.record, self.record_int = {}, {}
        for name, md in self.descriptions.items():
            outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
            int_outputs = [v.name for v in md.modelVariables if v.causality == "output"
                           and v.type in ("Integer", "Boolean")]
            wanted = list((record or {}).get(name, outputs + int_outputs))
            missing = [w for w in wanted if w not in outputs and w not in int_outputs]
            if missing:
                raise MapError(f"record.{name}: {missing} are not Real, Integer or Boolean outputs of {name}")
            self.record[name] = [w for w in wanted if w in outputs]
            self.record_int[name] = [w for w in wanted if w in int_outputs]
        self.order = list(cmap.order or cmap.fmus)
        if self.coupling == "jacobi":
            self.order = list(cmap.fmus)

    # ------------------------------------------------------------------ set-up
    def _instantiate(self, start_time: float, stop_time: float) -> list[_Plan]:
        slaves: dict[str, FmuSlave] = {}
        try:
            for name in self.order:
                spec = self.cmap.fmus[name]
                slave = FmuSlave(spec.path, name)
                slaves[name] = slave
                start_inputs = {s.variable: float(np.atleast_1d(s.values)[0]) for s in self.inputs if s.fmu == name}
                values = {**spec.parameters, **self.overrides.get(name, {}), **spec.inputs, **start_inputs}
                slave.initialize(start_time, values, stop_time)
        except BaseException:
            for slave in slaves.values():
                slave.close()
            raise
        index = {name: k for k, name in enumerate(self.order)}
        # slots: per FMU, its connection sources grouped by consumer, then the recorded outputs
        plans: list[_Plan] = []
        column = 1
        int_column = 0
        slot_of: dict[tuple[str, str, str], int] = {}
        for name in self.order:
            names: list[str] = []
            for consumer in self.order:
                for c in self.cmap.connections:
                    if c.source_fmu == name and c.target_fmu == consumer:
                        slot_of[(name, c.target_fmu, c.target)] = column + len(names)
                        names.append(c.source)
            recorded = [(n, column + len(names) + j) for j, n in enumerate(self.record[name])]
            names += self.record[name]
            refs = [slaves[name].variable(n).valueReference for n in names]
            plan = _Plan(slaves[name], column, (ctypes.c_uint * max(1, len(refs)))(*refs), len(refs), [], recorded)
            ints = self.record_int[name]
            if ints:
                int_refs = [slaves[name].variable(n).valueReference for n in ints]
                plan.int_vr = (ctypes.c_uint * len(int_refs))(*int_refs)
                plan.n_int = len(int_refs)
                plan.int_column = int_column
                plan.int_recorded = [(n, int_column + j) for j, n in enumerate(ints)]
                int_column += len(ints)
            plans.append(plan)
            column += len(names)
        self.width = column
        self.int_width = int_column
        for plan in plans:
            name = plan.slave.name
            for source in self.order:
                feeds = [c for c in self.cmap.connections if c.source_fmu == source and c.target_fmu == name]
                if not feeds:
                    continue
                refs = [plan.slave.variable(c.target).valueReference for c in feeds]
                offset = slot_of[(source, name, feeds[0].target)]
                plan.segments.append(_Segment(index[source], offset, len(feeds), (ctypes.c_uint * len(refs))(*refs)))
        return plans

    def _driven_schedule(self, n: int, plans: list[_Plan]):
        """Per FMU, a buffer of its driven inputs and the steps at which their values change."""
        schedules = []
        index = {p.slave.name: k for k, p in enumerate(plans)}
        for name in self.order:
            signals = [s for s in self.inputs if s.fmu == name]
            if not signals:
                continue
            table = np.empty((n, len(signals)))
            for j, s in enumerate(signals):
                values = np.asarray(s.values, dtype=float)
                if values.ndim == 0:
                    table[:, j] = values
                elif len(values) < n:
                    raise ValueError(f"scenario input {name}.{s.variable}: {len(values)} values for {n} steps")
                else:
                    table[:, j] = values[:n]
                if not np.all(np.isfinite(table[:, j])):
                    raise ValueError(f"scenario input {name}.{s.variable}: values must be finite")
            change = np.flatnonzero(np.any(np.diff(table, axis=0) != 0.0, axis=1)) + 1
            if len(change) == 0:
                continue   # constant: already set as a start value at initialization
            slave = plans[index[name]].slave
            buf = slave.real_buffer([s.variable for s in signals])
            schedules.append((index[name], buf, table, set(change.tolist())))
        return schedules

    # ------------------------------------------------------------------ run
    def run(self, stop_time: float, start_time: float = 0.0) -> Result:
        h = self.step_size
        n = int(round((stop_time - start_time) / h))
        if n < 1 or abs(start_time + n * h - stop_time) > 1e-9 * max(1.0, abs(stop_time)):
            raise ValueError(f"stop time {stop_time} s is not start time {start_time} s plus a whole number "
                             f"of {h} s steps")
        plans = self._instantiate(start_time, stop_time)
        D = self.decimation
        n_rows = n // D + 1
        data = np.zeros((n_rows + 2, self.width))   # the last two rows are scratch for decimation
        base = data.ctypes.data
        row_bytes = self.width * DOUBLE
        scratch = base + n_rows * row_bytes

        def row(k: int) -> int:
            if D == 1:
                return base + k * row_bytes
            return base + (k // D) * row_bytes if k % D == 0 else scratch + (k % 2) * row_bytes

        idata = np.zeros((n_rows + 2, max(self.int_width, 1)), dtype=np.int32)
        ibase = idata.ctypes.data
        irow_bytes = max(self.int_width, 1) * 4
        int_gets = []
        for p in plans:
            if p.n_int:
                fn = p.slave._fmu.dll.fmi2GetInteger
                fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
                fn.restype = ctypes.c_int
                int_gets.append((p.slave, p.slave.component, fn, p.int_vr, p.n_int, p.int_column * 4))

        def int_row(k: int) -> int:
            if D == 1 or k % D == 0:
                return ibase + (k // D) * irow_bytes
            return ibase + n_rows * irow_bytes

        def read_ints(k: int) -> None:
            address = int_row(k)
            for slave, comp, fn, vr, cnt, off in int_gets:
                status = fn(comp, vr, cnt, address + off)
                if status > 1:
                    slave._check("fmi2GetInteger", status)

        schedules = self._driven_schedule(n, plans)
        calls = [(p.slave, p.slave.component, p.slave._get_real, p.slave._set_real, p.slave._do_step, p.vr_out,
                  p.n_out, p.column * DOUBLE,
                  [(s.source, s.offset * DOUBLE, s.count, s.vr) for s in p.segments]) for p in plans]
        failure = None
        last_row = 0
        k = 0
        from tqdm import tqdm
        show = self.progress if self.progress is not None else n >= 50_000
        bar = tqdm(total=n, unit="step", disable=not show, mininterval=0.5, leave=False)
        try:
            r0 = row(0)
            for slave, comp, get, _, _, vr_out, n_out, col, _ in calls:
                status = get(comp, vr_out, n_out, r0 + col)
                if status > 1:
                    slave._check("fmi2GetReal", status)
            if int_gets:
                read_ints(0)
            gauss_seidel = self.coupling == "gauss-seidel"
            # flat lists of the calls, so the hot loop only unpacks tuples and calls C
            sets = [(slave, comp, set_, vr, cnt, col_off, src)
                    for (slave, comp, get, set_, step, vr_out, n_out, col, segs) in calls
                    for src, col_off, cnt, vr in segs]
            steps = [(slave, comp, step) for (slave, comp, get, set_, step, *_rest) in calls]
            gets = [(slave, comp, get, vr_out, n_out, col)
                    for (slave, comp, get, set_, step, vr_out, n_out, col, segs) in calls]
            for chunk in range(0, n, 2000):
                end = min(chunk + 2000, n)
                for k in range(chunk, end):
                    t = start_time + k * h
                    if D == 1:
                        now = base + k * row_bytes
                        nxt = now + row_bytes
                    else:
                        now, nxt = row(k), row(k + 1)
                    if schedules:
                        for j, buf, table, change in schedules:
                            if k in change:
                                buf.values[:] = table[k]
                                calls[j][0].set_real(buf)
                    if gauss_seidel:
                        for j, (slave, comp, get, set_, step, vr_out, n_out, col, segs) in enumerate(calls):
                            for src, off, cnt, vr in segs:
                                status = set_(comp, vr, cnt, (nxt if src < j else now) + off)
                                if status > 1:
                                    slave._check("fmi2SetReal", status)
                            status = step(comp, t, h, 1)
                            if status > 1:
                                slave.time = t
                                slave._check("fmi2DoStep", status)
                            status = get(comp, vr_out, n_out, nxt + col)
                            if status > 1:
                                slave._check("fmi2GetReal", status)
                    else:
                        for slave, comp, set_, vr, cnt, off, _ in sets:
                            status = set_(comp, vr, cnt, now + off)
                            if status > 1:
                                slave._check("fmi2SetReal", status)
                        for slave, comp, step in steps:
                            status = step(comp, t, h, 1)
                            if status > 1:
                                slave.time = t
                                slave._check("fmi2DoStep", status)
                        for slave, comp, get, vr_out, n_out, col in gets:
                            status = get(comp, vr_out, n_out, nxt + col)
                            if status > 1:
                                slave._check("fmi2GetReal", status)
                    if int_gets:
                        address = ibase + (k + 1) * irow_bytes if D == 1 else int_row(k + 1)
                        for slave, comp, fn, vr, cnt, off in int_gets:
                            status = fn(comp, vr, cnt, address + off)
                            if status > 1:
                                slave._check("fmi2GetInteger", status)
                    if D == 1 or (k + 1) % D == 0:
                        last_row = (k + 1) // D
                bar.update(end - chunk)
        except FmuCallError as exc:
            failure = str(exc)
        finally:
            bar.close()
            for slave, *_ in calls:
                slave.close()
        rows = data[:last_row + 1]
        time = start_time + (np.arange(last_row + 1) * D) * h   # the same t0 + k*h as the steps
        irows = idata[:last_row + 1]
        signals = {p.slave.name: {**{name: rows[:, column].copy() for name, column in p.recorded},
                                  **{name: irows[:, column].astype(float) for name, column in p.int_recorded}}
                   for p in plans}
        result = Result(time, signals, self.coupling, h, failure, list(self.notes))
        if failure:
            raise SimulationError(f"co-simulation stopped: {failure}", result)
        return result
