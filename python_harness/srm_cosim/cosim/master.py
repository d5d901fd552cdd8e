"""The co-simulation master: couples FMUs at a fixed step through a connection map: FMI 2.0 and
3.0, Co-Simulation and Model Exchange (fmi/members.py), mixed in one map.

It is three parts, after libcosim's split (docs/master.md): the system structure (system.py:
the wiring and row layout, built once from the map), the fixed-step algorithm (algorithm.py:
one coupling step for Jacobi, one for Gauss-Seidel) and the observer (observer.py: the rows
the FMUs record into). This module validates, instantiates, applies the scenario's inputs
between runs of steps, and hands back a Result, also when an FMU fails."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from srm_cosim.cosim.algorithm import ALGORITHMS
from srm_cosim.cosim.connections import COUPLINGS, ConnectionMap, MapError, validate
from srm_cosim.cosim.finite import FiniteGuard, NonFiniteOutput
from srm_cosim.cosim.isolate import run_isolated
from srm_cosim.cosim.kernel import NATIVE, choose
from srm_cosim.cosim.limits import Limits
from srm_cosim.cosim.observer import Observer, step_count
from srm_cosim.cosim.results import Result, SimulationError
from srm_cosim.cosim.system import Member, SystemStructure, build_structure, recorded_outputs
from srm_cosim.errors import UserError
from srm_cosim.fmi.flat import FlatDescription
from srm_cosim.fmi.fmu import FmuCallError, RealBuffer, file_key, model_description
from srm_cosim.fmi.fmu3 import native_steppable
from srm_cosim.fmi.instance import Instance
from srm_cosim.fmi.kinds import CO_SIMULATION
from srm_cosim.fmi.members import member_kind, open_fmu
from srm_cosim.fmi.solver import Solver, check_step

CHUNK = 2000  # steps between progress updates (and the longest run of steps without a Python check)


class Session:
    """FMU instances kept between runs, for a sweep of many short runs over the same FMUs: a run
    given the session takes each FMU's instance from it, brought back to its instantiated state
    by fmi2Reset (start values, the machine data it loaded kept), instead of instantiating it
    again; set-up is then the initialization alone. The results are bit-identical to those of
    fresh instances (tests/test_kernel.py).

        with Session() as session:
            for speed in speeds:
                run_drive(Scenario(speed=speed), session=session)

    One instance per FMU name of the map and FMU file (a map with two FMUs of one file gets two);
    instances are freed by close() or at the end of the `with` block. Not for concurrent runs:
    one session per thread or process."""

    def __init__(self) -> None:
        self._instances: dict[tuple[str, tuple[str, int, int], Solver | None], Instance] = {}
        self._used: set[int] = set()  # instances that ran since they were instantiated or reset
        self.reused = 0  # how many times an instance was reset for another run (for the bench)

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def instance(self, name: str, path: Path, solver: Solver | None = None) -> Instance:
        """The instance of FMU `name` from `path`: a fresh one the first time, else the kept one
        after fmi2Reset (its logged messages cleared, so a failure reports this run's)."""
        key = (name, file_key(path), solver)
        fmu = self._instances.get(key)
        if fmu is None or fmu.freed:
            fmu = self._instances[key] = open_fmu(path, name, solver=solver)
        elif id(fmu) in self._used:
            fmu.reset()
            fmu.clear_log()
            self.reused += 1
        self._used.add(id(fmu))
        return fmu

    def close(self) -> None:
        for fmu in self._instances.values():
            fmu.close()
        self._instances.clear()
        self._used.clear()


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


class Progress(Protocol):
    """What a run reports its progress to (a tqdm bar is one)."""

    def update(self, steps: int) -> object: ...

    def close(self) -> object: ...


#: called with the run's number of steps, it gives the run's progress display
ProgressFactory = Callable[[int], Progress]


class _NoProgress:
    def update(self, steps: int) -> None:
        pass

    def close(self) -> None:
        pass


class Master:
    """Parameters:
    cmap        the connection map (validated here against the model descriptions)
    coupling    "jacobi" or "gauss-seidel" (default: the map's, else jacobi)
    step_size   the communication step [s] (default: the map's, else 1e-4)
    record      per FMU, the outputs to record (default: every output)
    decimation  record every n-th communication point
    inputs      scenario-driven inputs
    overrides   extra parameters per FMU, applied over the map's
    progress    a progress display: called with the run's step count, it returns an object whose
                update(steps) the run calls as it goes and close() at the end (see Progress);
                None or False: none (srm_cosim.drive.progress has a tqdm bar)
    allow_unit_mismatch  run connections whose units differ in dimension or cannot be checked,
                unconverted and with a note, instead of refusing the map
    kernel      what steps the run: "native" (the C kernel, kernel.py), "python" (the loops of
                algorithm.py) or None: native when it loads here, else python with a note in the
                Result saying so; both give bit-identical results
    limits      what a misbehaving FMU is allowed (limits.py: call timeout, memory, NaN outputs,
                log volume); default: the map's (ConnectionMap.limits). A call timeout or memory
                limit runs the FMUs in a child process (isolate.py)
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
        progress: ProgressFactory | bool | None = None,
        allow_unit_mismatch: bool = False,
        kernel: str | None = None,
        limits: Limits | None = None,
    ):
        self.cmap = cmap
        self.limits = limits or cmap.limits
        self.in_child = False  # isolate.py sets it in the child that runs the FMUs
        self.open: Callable[..., Instance] = open_fmu  # what instantiates a member (isolate.py notes its calls)
        self.memory_base: int | None = None  # the child's address space [bytes] under a memory limit
        self.kernel, kernel_note = choose(kernel)
        self.coupling = coupling or cmap.coupling or "jacobi"
        if self.coupling not in COUPLINGS:
            raise MapError(f"coupling: expected one of {COUPLINGS}, got {self.coupling!r}")
        self.step_size = step_size or cmap.step_size or 1e-4
        if not (self.step_size > 0 and math.isfinite(self.step_size)):
            raise UserError(f"step size must be a positive number of seconds, got {self.step_size}")
        if decimation < 1:
            raise UserError(f"decimation must be >= 1, got {decimation}")
        self.decimation = decimation
        self.inputs = list(inputs)
        self.progress = progress or None
        self.overrides = overrides or {}
        for name, spec in cmap.fmus.items():
            if not spec.path.is_file():
                raise MapError(f"fmus.{name}.path: FMU '{spec.path}' does not exist")
        self.descriptions = {n: model_description(s.path) for n, s in cmap.fmus.items()}
        self.kinds = {n: member_kind(s.path, s.solver) for n, s in cmap.fmus.items()}  # refuses what it cannot run
        for name, spec in cmap.fmus.items():
            if spec.solver is not None:
                check_step(spec.solver, self.step_size, f"fmus.{name}.solver")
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
        self.kernel, kernel_note = self._kernel_for(self.kernel, kernel_note)
        if kernel_note:
            self.notes = [*self.notes, kernel_note]
        # wall times [s] of the last run: "setup" (instantiate or reset, and initialize every FMU)
        # and "stepping" (every step, scenario inputs included), for the benchmarks
        self.timing: dict[str, float] = {}
        self.allocate: Any = np.zeros  # the observer's matrices (isolate.py puts them in shared memory)

    def _kernel_for(self, kernel: str, note: str | None) -> tuple[str, str | None]:
        """The native kernel steps FMI 2.0 Co-Simulation members, and FMI 3.0 ones whose stepped
        variables are Float64 and Int32 scalars (their own C entry points); a map with any other
        member steps in Python, with a note (the results are the same)."""
        others = [f"{m.name} ({self.kinds[m.name].label})" for m in self.structure.members if not self._native(m)]
        if kernel != "native" or not others:
            return kernel, note
        return "python", (
            f"kernel python: {', '.join(others)} stepped through Python; the native kernel steps FMI 2.0 "
            "Co-Simulation members and FMI 3.0 ones of Float64 and Int32 scalars only"
        )

    def _native(self, member: Member) -> bool:
        kind, md = self.kinds[member.name], self.descriptions[member.name]
        if kind.native_cs2:
            return True
        if kind.interface != CO_SIMULATION or not isinstance(md, FlatDescription):
            return False
        inputs = [vr for feed in member.feeds for vr in feed.input_vrs]
        return native_steppable(md, [*member.output_vrs, *inputs], member.int_vrs)

    def _check_inputs(self) -> None:
        for s in self.inputs:
            if s.fmu not in self.descriptions:
                raise MapError(f"scenario input {s.fmu}.{s.variable}: no FMU named '{s.fmu}' in the map")
            var = {v.name: v for v in self.descriptions[s.fmu].modelVariables}.get(s.variable)
            if var is None or var.causality != "input" or var.type != "Real":
                raise MapError(f"scenario input {s.fmu}.{s.variable}: expected a Real input of {s.fmu}")

    # ------------------------------------------------------------------ set-up
    def start_values(self, name: str) -> dict[str, Any]:
        """What FMU `name` is given in initialization mode, in the order it is set: the map's
        parameters and inputs, then what the caller sets by name (which wins over the map's), then
        the first value of each scenario input driving it."""
        spec = self.cmap.fmus[name]
        start_inputs = {s.variable: float(np.atleast_1d(s.values)[0]) for s in self.inputs if s.fmu == name}
        return {**spec.parameters, **spec.inputs, **self.overrides.get(name, {}), **start_inputs}

    def _instantiate(self, start_time: float, stop_time: float, session: Session | None = None) -> list[Instance]:
        """Every FMU instantiated (or taken from the session) and initialized, in stepping order;
        all freed if one fails (those of a session are reset at their next run instead)."""
        fmus: list[Instance] = []
        try:
            for name in self.order:
                spec = self.cmap.fmus[name]
                if session is not None:
                    fmu = session.instance(name, spec.path, spec.solver)
                else:
                    fmu = self.open(spec.path, name, solver=spec.solver)
                fmus.append(fmu)
                fmu.log_limit = (self.limits.log_lines, self.limits.log_bytes)
                fmu.initialize(self.start_values(name), start_time, stop_time)
        except BaseException:
            if session is None:
                for fmu in fmus:
                    fmu.close()
            raise
        return fmus

    def _driven(self, n: int, fmus: list[Instance]) -> list[_Driven]:
        """Per FMU, the scenario inputs that change during the run (constant ones were set as start
        values at initialization)."""
        driven = []
        for position, name in enumerate(self.order):
            signals = [s for s in self.inputs if s.fmu == name]
            if all(np.ndim(s.values) == 0 for s in signals):  # constants (or none): nothing changes
                for s in signals:
                    if not math.isfinite(float(s.values)):
                        raise UserError(f"scenario input {name}.{s.variable}: values must be finite")
                continue
            table = np.empty((n, len(signals)))
            for j, s in enumerate(signals):
                values = np.asarray(s.values, dtype=float)
                if values.ndim > 0 and len(values) < n:
                    raise UserError(f"scenario input {name}.{s.variable}: {len(values)} values for {n} steps")
                table[:, j] = values if values.ndim == 0 else values[:n]
                if not np.all(np.isfinite(table[:, j])):
                    raise UserError(f"scenario input {name}.{s.variable}: values must be finite")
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
    def run(self, stop_time: float, start_time: float = 0.0, session: Session | None = None) -> Result:
        """Runs from start_time to stop_time; with a session, on its instances (see Session),
        which stay alive after the run, else on fresh ones freed at the end. With a call timeout
        or a memory limit the run goes into a child process (isolate.run_isolated): a thread
        cannot stop an FMU's C call in progress, a parent can kill the process making it."""
        if self.limits.needs_child and not self.in_child:
            if session is not None:  # a sweep's points with a limit: fresh instances in each child
                self.notes = [
                    *self.notes,
                    "call_timeout / memory_limit: the FMUs ran in a child process on fresh instances, "
                    "not on the session's",
                ]
            return run_isolated(self, stop_time, start_time)
        h = self.step_size
        n = step_count(start_time, stop_time, h)
        clock = time.perf_counter()
        fmus = self._instantiate(start_time, stop_time, session)  # a failure here: FmuCallError, no rows
        self.timing = {"setup": time.perf_counter() - clock}

        def release() -> None:  # a session's instances stay for its next run
            if session is None:
                for fmu in fmus:
                    fmu.close()

        observer = Observer(self.structure, n, self.decimation, self.allocate)
        algorithms = NATIVE if self.kernel == "native" else ALGORITHMS
        try:
            algorithm = algorithms[self.coupling](fmus, self.structure, observer, start_time, h)
        except BaseException:
            release()
            raise
        guard = FiniteGuard(self.structure, self._output_names(), self.limits.nonfinite)
        try:
            failure, completed = self._step(n, fmus, algorithm, observer, guard)
        finally:
            release()
        points = start_time + observer.kept_points(completed) * h  # the same t0 + k*h as the steps
        ran = "native" if type(algorithm) in NATIVE.values() else "python"  # what stepped, not what was asked
        notes = [*self.notes, *(note for fmu in fmus for note in fmu.notes), *guard.notes]
        notes += [fmu.log_note for fmu in fmus if fmu.log_note]
        result = Result(points, observer.signals(completed), self.coupling, h, failure, notes, ran)
        if failure:
            raise SimulationError(f"co-simulation stopped: {failure}", result)
        return result

    def _output_names(self) -> dict[str, dict[int, str]]:
        """Per FMU, the names of its Real variables by value reference (for the finiteness guard)."""
        return {
            name: {v.valueReference: v.name for v in md.modelVariables if v.type in ("Real", "Float64")}
            for name, md in self.descriptions.items()
        }

    def _step(
        self, n: int, fmus: list[Instance], algorithm: Any, observer: Observer, guard: FiniteGuard
    ) -> tuple[str | None, int]:
        """Every step, in runs (_chunks), each run's recorded outputs checked by the guard; returns
        the failure (None: none) and the last point whose row is complete and kept."""
        bar = self.progress(n) if callable(self.progress) else _NoProgress()
        t0, h = algorithm.t0, algorithm.h
        checked = 0  # the points before this one are checked
        try:
            driven = self._driven(n, fmus)
            algorithm.start()
            clock = time.perf_counter()
            for k0, k1 in self._chunks(n, driven):
                for d in driven:
                    if k0 in d.changes:
                        d.buffer.values[:] = d.table[k0]
                        fmus[d.member].write(d.buffer)
                algorithm.advance(k0, k1)
                rows, points = observer.kept_between(checked, k1)
                guard.check(observer.real[rows], points, t0, h)  # a view: rows are consecutive
                checked = k1 + 1
                bar.update(k1 - k0)
            self.timing["stepping"] = time.perf_counter() - clock
            return None, algorithm.completed
        except NonFiniteOutput as exc:
            return str(exc), exc.point - 1
        except FmuCallError as exc:  # a NaN that an FMU made before may be the cause: it is reported first
            completed = algorithm.completed
            try:
                rows, points = observer.kept_between(checked, completed)
                guard.check(observer.real[rows], points, t0, h)
            except NonFiniteOutput as first:
                return f"{first}; then {exc.brief}", first.point - 1
            return str(exc), completed
        finally:
            bar.close()
