"""Reading and writing an FMI 3.0 instance's values through the scalar view (flat.py), with the
calling convention of fmi2GetReal / fmi2SetReal: (instance, value references of the view, count,
address of `count` doubles, or of int32 for fmi2GetInteger). The master's loops, its scenario
inputs and its recording rows then work on an FMI 3.0 member as on an FMI 2.0 one.

Each list of value references the master passes is worked out once into a plan: per FMI 3.0 type
the variables to call (an array whole: FMI 3.0 sets and gets arrays as a whole), where each of
the view's values sits in what the call returns, and the conversions (Float32 and every integer
type to and from the row's double or int32). An array input of which the map sets some elements
keeps the others at the values last set (initially their start values). A list of Float64
scalars, the common case, is a plan of one direct call on the row's memory."""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from srm_cosim.fmi.flat import Element

CTYPES: dict[str, Any] = {
    "Float64": ctypes.c_double,
    "Float32": ctypes.c_float,
    "Int8": ctypes.c_int8,
    "UInt8": ctypes.c_uint8,
    "Int16": ctypes.c_int16,
    "UInt16": ctypes.c_uint16,
    "Int32": ctypes.c_int32,
    "UInt32": ctypes.c_uint32,
    "Int64": ctypes.c_int64,
    "UInt64": ctypes.c_uint64,
    "Boolean": ctypes.c_bool,
}
ERROR = 3  # fmi3Error
INT32 = np.iinfo(np.int32)


def _start_value(kind: str, start: str | None) -> Any:
    if start is None:
        return 0
    if kind == "Boolean":
        return start.lower() in ("true", "1")
    return float(start) if kind.startswith("Float") else int(start)


@dataclass
class _Group:
    """The variables of one FMI 3.0 type in a plan, called at once."""

    kind: str
    vrs: Any  # ctypes array of the FMU's value references
    count: int  # variables
    buffer: Any  # ctypes array of every element of those variables
    values: np.ndarray  # the same memory as numpy
    positions: np.ndarray  # the positions in the caller's list ...
    picks: np.ndarray  # ... and where each sits in the buffer
    segments: tuple[tuple[int, int, int], ...]  # (value reference, first element in buffer, size)


@dataclass
class _Plan:
    direct: Any  # Float64 scalars only: the FMU's value references for one direct call, else None
    groups: list[_Group]
    staging: np.ndarray  # the caller's count values as doubles


# fmi3Get<T> / fmi3Set<T>(instance, vrs, nvr, values, nValues), every pointer untyped: the row's
# address passes as an int (fmpy's own bindings want typed pointers)
_ARRAY_CALL = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_size_t
)


class _Functions(dict[str, Callable[..., int]]):
    """The FMU's fmi3Get<T> / fmi3Set<T> with untyped pointers, bound on first use."""

    def __init__(self, dll: Any):
        super().__init__()
        self.dll = dll

    def __missing__(self, name: str) -> Callable[..., int]:
        where = ctypes.cast(getattr(self.dll, name), ctypes.c_void_p).value
        if where is None:
            raise KeyError(f"the FMU's library has no {name}")
        function = self[name] = _ARRAY_CALL(where)
        return function


class Fmi3Values:
    """The typed calls of one FMI 3.0 instance (its library's functions, by name) for the view's
    value references (`elements`). `starts`: the view's start values by value reference."""

    def __init__(
        self,
        dll: Any,
        elements: Mapping[int, Element],
        starts: Mapping[int, str | None],
        note: Callable[[str], None],
    ):
        self.dll, self.elements, self.note = dll, elements, note
        self.functions = _Functions(dll)
        self.current: dict[int, np.ndarray] = {}  # per array variable: its elements as last set
        for vr, e in elements.items():
            if e.size > 1:
                array = self.current.setdefault(e.vr, np.zeros(e.size, np.dtype(CTYPES[e.type])))
                array[e.index] = _start_value(e.type, starts.get(vr))
        self._plans: dict[tuple[int, ...], _Plan] = {}

    def plan(self, refs: Sequence[int]) -> _Plan:
        key = tuple(refs)
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = self._make_plan(key)
        return plan

    def _make_plan(self, refs: tuple[int, ...]) -> _Plan:
        try:
            chosen = [self.elements[vr] for vr in refs]
        except KeyError as exc:
            raise KeyError(f"no variable with value reference {exc.args[0]} in the scalar view") from None
        staging = np.zeros(len(refs))
        if all(e.type == "Float64" and e.size == 1 for e in chosen):
            return _Plan((ctypes.c_uint * max(1, len(refs)))(*[e.vr for e in chosen]), [], staging)
        groups = []
        for kind in dict.fromkeys(e.type for e in chosen):
            positions = [j for j, e in enumerate(chosen) if e.type == kind]
            variables = list(dict.fromkeys((chosen[j].vr, chosen[j].size) for j in positions))
            offsets, segments, total = {}, [], 0
            for vr, size in variables:
                offsets[vr] = total
                segments.append((vr, total, size))
                total += size
            buffer = (CTYPES[kind] * max(1, total))()
            values = np.ctypeslib.as_array(buffer)[:total]
            picks = np.array([offsets[chosen[j].vr] + chosen[j].index for j in positions], dtype=np.intp)
            vrs = (ctypes.c_uint * len(variables))(*[vr for vr, _ in variables])
            groups.append(
                _Group(kind, vrs, len(variables), buffer, values, np.array(positions), picks, tuple(segments))
            )
        return _Plan(None, groups, staging)

    def get(self, instance: Any, refs: Sequence[int], address: int, integers: bool = False) -> int:
        """The values of `refs` into `address`: doubles, or int32 (integers) for Integer and Boolean."""
        plan = self.plan(refs)
        count = len(refs)
        if plan.direct is not None and not integers:
            return self.functions["fmi3GetFloat64"](instance, plan.direct, count, address, count)
        status = 0
        for g in plan.groups:
            status = max(status, self.functions[f"fmi3Get{g.kind}"](instance, g.vrs, g.count, g.buffer, len(g.values)))
            plan.staging[g.positions] = g.values[g.picks]
        if status > 2:
            return status
        if integers:
            if count and (plan.staging.min() < INT32.min or plan.staging.max() > INT32.max):
                self.note("[Error] master: an integer output is outside the int32 range the recording keeps")
                return ERROR
            ctypes.memmove(address, plan.staging.astype(np.int32).ctypes.data, 4 * count)
        else:
            ctypes.memmove(address, plan.staging.ctypes.data, 8 * count)
        return status

    def set(self, instance: Any, refs: Sequence[int], address: int) -> int:
        """The doubles at `address` into `refs` (an integer or Boolean one takes a whole value)."""
        plan = self.plan(refs)
        count = len(refs)
        if plan.direct is not None:
            return self.functions["fmi3SetFloat64"](instance, plan.direct, count, address, count)
        ctypes.memmove(plan.staging.ctypes.data, address, 8 * count)
        status = 0
        for g in plan.groups:
            given = plan.staging[g.positions]
            if not g.kind.startswith("Float") and not np.all(given == np.round(given)):
                self.note(f"[Error] master: a {g.kind} input was given a value that is not a whole number")
                return ERROR
            for vr, first, size in g.segments:
                if size > 1:
                    g.values[first : first + size] = self.current[vr]
            g.values[g.picks] = given
            for vr, first, size in g.segments:
                if size > 1:
                    self.current[vr][:] = g.values[first : first + size]
            status = max(status, self.functions[f"fmi3Set{g.kind}"](instance, g.vrs, g.count, g.buffer, len(g.values)))
        return status
