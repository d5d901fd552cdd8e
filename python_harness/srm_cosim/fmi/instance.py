"""What the master needs of an FMU instance, whatever its FMI version and kind: the name-based
look-ups, the status check that turns a failing call into FmuCallError, preallocated buffers of
Real values, and the four stepping entry points with the calling convention of FMI 2.0's
(fmi2SetReal / fmi2GetReal / fmi2GetInteger: component, value references, count, address;
fmi2DoStep: component, t, h, flag). fmu.py (FMI 2.0 CS) binds them to the FMU's own functions;
fmu3.py (FMI 3.0 CS) and me.py (Model Exchange) to Python code that calls fmpy's."""

from __future__ import annotations

import ctypes
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from fmpy.model_description import ModelDescription, ScalarVariable

from srm_cosim.errors import SrmCosimError
from srm_cosim.fmi.kinds import Kind

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL, FMI2_PENDING = range(6)
LOG_LINES, LOG_BYTES = 10_000, 4_000_000  # what an instance keeps of its messages by default (cosim/limits.py)


class FmuCallError(SrmCosimError, RuntimeError):
    """An FMI call returned Discard, Error or Fatal (or the instance could not be created)."""

    def __init__(
        self, instance: str, function: str, status: int, time: float | None, messages: list[str], detail: str = ""
    ):
        when = f" at t = {time:.9g} s" if time is not None else ""
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        self.prefix = "fmi3" if function.startswith("fmi3") else "fmi2"  # the status type's name
        self.detail = detail  # what the master makes of the status (Discard, Pending), or ""
        text = f"{instance}: {function} returned {self.prefix}{label}{when}{detail}"
        if messages:
            text += "\n  " + "\n  ".join(messages[-5:])
        super().__init__(text)
        self.instance, self.function, self.status, self.time = instance, function, status, time
        self.messages = list(messages)
        self.label = label

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Picklable (an isolated run's child hands it to the parent): rebuilt from its parts."""
        return FmuCallError, (self.instance, self.function, self.status, self.time, self.messages, self.detail)

    @property
    def brief(self) -> str:
        """One line: what the FMU said last (its reason), then which call failed."""
        when = f" at t = {self.time:.9g} s" if self.time is not None else ""
        reason = next(
            (m.split(": ", 1)[-1] for m in reversed(self.messages) if m.startswith(("[Error]", "[Fatal]"))), None
        )
        call = f"{self.function} returned {self.prefix}{self.label}{when}"
        if self.detail:
            return f"{self.instance}: {call}{self.detail}"
        return f"{self.instance}: {reason} ({call})" if reason else f"{self.instance}: {call}"


@dataclass
class RealBuffer:
    """Value references and values of a fixed list of Real variables, allocated once."""

    names: list[str]
    vr: Any = field(repr=False)
    raw: Any = field(repr=False)
    values: np.ndarray = field(repr=False)

    @classmethod
    def of(cls, names: list[str], refs: list[int]) -> RealBuffer:
        vr = (ctypes.c_uint * max(1, len(refs)))(*refs)
        raw = (ctypes.c_double * max(1, len(refs)))()
        values = np.ctypeslib.as_array(raw)[: len(refs)]
        return cls(list(names), vr, raw, values)


def address(pointer: Any) -> int:
    """The address a stepping entry point was given: an int, or a ctypes array or pointer."""
    if isinstance(pointer, int):
        return pointer
    if isinstance(pointer, ctypes.Array):
        return ctypes.addressof(pointer)
    return ctypes.cast(pointer, ctypes.c_void_p).value or 0


class Instance:
    """The part of every instance the master steps (see the module's docstring). Subclasses set
    component and the c_* entry points, and `calls`: the names of their own functions for the
    FMI 2.0 names the master's loops report a failure with."""

    calls: dict[str, str] = {}

    def __init__(self, path: Path, instance_name: str, md: ModelDescription, kind: Kind):
        self.path = path
        self.name = instance_name
        self.model_description = md
        self.kind = kind
        self.variables: dict[str, ScalarVariable] = {v.name: v for v in md.modelVariables}
        self.messages: list[str] = []  # the first log_limit[0] lines (and log_limit[1] bytes) of a run
        self.log_limit = (LOG_LINES, LOG_BYTES)
        self.logged_bytes = 0
        self.dropped_lines = 0  # messages past the limit: counted, the last five kept in _tail
        self.dropped_bytes = 0
        self._tail: deque[str] = deque(maxlen=5)
        self.grid = (0.0, 0.0, 0)  # (t0, h, k): the current communication point is t0 + k*h
        self.freed = False
        self.fatal = False  # a call returned Fatal: no further call to this FMU is allowed
        self.component: Any = None
        self.fmpy: Any = None  # fmpy's instance (FMU2Slave, FMU2Model, FMU3Slave, FMU3Model)
        self.c_set_real: Callable[..., int]
        self.c_get_real: Callable[..., int]
        self.c_get_integer: Callable[..., int]
        self.c_do_step: Callable[..., int]

    @property
    def notes(self) -> list[str]:
        """What a run's Result notes about this member (how it was run, when not as FMI 2.0 CS)."""
        return []

    def __enter__(self) -> Instance:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Terminate (refused after an error: ignored) and FreeInstance through fmpy; idempotent.
        After a Fatal status nothing: FMI allows no further call to the FMU, not even FreeInstance
        (the instance's memory is left to the process's end)."""
        if self.freed:
            return
        self.freed = True
        if self.fatal:
            return
        try:
            self.fmpy.terminate()
        except Exception:
            pass
        self.fmpy.freeInstance()

    def initialize(
        self, parameters: Mapping[str, Any] | None = None, start_time: float = 0.0, stop_time: float | None = None
    ) -> Instance:
        """Start values and parameters set, initialization done: ready to step."""
        raise NotImplementedError

    def reset(self) -> None:
        """Back to the instantiated state (start values)."""
        raise NotImplementedError

    def set(self, values: Mapping[str, Any]) -> None:
        """Sets variables by name."""
        raise NotImplementedError

    def get(self, name: str) -> Any:
        """One variable's value by name."""
        raise NotImplementedError

    def _log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        text = (category or b"").decode(errors="replace"), (message or b"").decode(errors="replace")
        line = f"[{label}] {text[0]}: {text[1]}"
        lines, size = self.log_limit
        if len(self.messages) < lines and self.logged_bytes + len(line) <= size:
            self.messages.append(line)
            self.logged_bytes += len(line)
        else:  # a flood: counted, and the last few kept for the message of a failure
            self.dropped_lines += 1
            self.dropped_bytes += len(line)
            self._tail.append(line)

    def recent_messages(self) -> list[str]:
        """What a failure reports: the kept messages, then the last ones dropped by the limit."""
        return [*self.messages, *self._tail] if self._tail else self.messages

    def clear_log(self) -> None:
        """Messages and their counts back to none (a session's instance, at its next run)."""
        self.messages.clear()
        self._tail.clear()
        self.logged_bytes = self.dropped_lines = self.dropped_bytes = 0

    @property
    def log_note(self) -> str | None:
        """A run's note on the messages the limit dropped (None: none dropped)."""
        if not self.dropped_lines:
            return None
        lines, size = self.log_limit
        return (
            f"{self.name}: {self.dropped_lines:,} log lines ({self.dropped_bytes:,} bytes) dropped after the first "
            f"{len(self.messages):,} (limit: {lines:,} lines, {size:,} bytes; --log-limit, coupling.log_lines, "
            "coupling.log_bytes)"
        )

    @property
    def time(self) -> float:
        """The current communication point [s]."""
        t0, h, k = self.grid
        return t0 + k * h

    def check(self, function: str, status: int, time: float | None = None) -> int:
        """Raises FmuCallError for a status above Warning; returns the status otherwise. A
        Discard from a step stops the run there (with the FMU's last successful time); Pending
        is refused: only an asynchronous step may return it, which the master never asks for."""
        if status > FMI2_WARNING:
            self.fatal = self.fatal or status == FMI2_FATAL
            call = self.calls.get(function, function)
            detail = ""
            if status == FMI2_DISCARD and function == "fmi2DoStep":
                last = self.last_successful_time()
                known = f" (its last successful time: {last:.9g} s)" if last is not None else ""
                detail = (
                    f": the FMU could not complete the step{known}; the run stops at the step's start "
                    "(a fixed-step master does not retry with a smaller step)"
                )
            elif status == FMI2_PENDING:
                detail = (
                    ": only an asynchronous step may return it (canRunAsynchronuously), which the master "
                    "never asks for; refused"
                )
            when = self.time if time is None else time
            raise FmuCallError(self.name, call, status, when, self.recent_messages(), detail)
        return status

    def last_successful_time(self) -> float | None:
        """After a Discarded step: fmi2GetRealStatus(fmi2LastSuccessfulTime), None when unknown."""
        return None

    def _call(self, function: str, call: Callable[..., Any], *args: Any) -> Any:
        """A call through fmpy's wrapper, whose failures become FmuCallError with the status."""
        try:
            return call(*args)
        except Exception as exc:
            status = getattr(exc, "status", FMI2_ERROR)
            self.fatal = self.fatal or status == FMI2_FATAL
            raise FmuCallError(self.name, function, status, self.time, self.recent_messages()) from None

    # ------------------------------------------------------------------ look-ups
    def variable(self, name: str) -> ScalarVariable:
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"{self.name}: no variable named '{name}'") from None

    def refs(self, names: Iterable[str]) -> list[int]:
        return [self.variable(n).valueReference for n in names]

    # ------------------------------------------------------------------ preallocated buffers
    def real_buffer(self, names: Iterable[str]) -> RealBuffer:
        names = list(names)
        return RealBuffer.of(names, self.refs(names))

    def read(self, buf: RealBuffer) -> None:
        """The buffer's variables into its values."""
        self.check("fmi2GetReal", self.c_get_real(self.component, buf.vr, len(buf.names), buf.raw))

    def write(self, buf: RealBuffer) -> None:
        """The buffer's values into its variables."""
        self.check("fmi2SetReal", self.c_set_real(self.component, buf.vr, len(buf.names), buf.raw))

    def do_step(self, h: float, t: float | None = None) -> None:
        """One step of h from t (default: the current point). Time stays on the grid t0 + k*h; a
        step of another size, or from another time, starts a new grid there."""
        t0, grid_h, k = self.grid
        if t is None:
            t = self.time
        if h != grid_h or t != t0 + k * grid_h:
            t0, k = t, 0
        self.check("fmi2DoStep", self.c_do_step(self.component, t, h, 1), time=t)
        self.grid = (t0, h, k + 1)
