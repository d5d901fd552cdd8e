"""The fixed-step algorithms: one coupling step for Jacobi and one for Gauss-Seidel, run over a
range of steps on the observer's rows (see docs/master.md).

- Jacobi: every FMU's inputs are read from the row of t_k, then every FMU steps over
  [t_k, t_k + h] and writes its outputs to the row of t_k+1. A controller's output computed from
  the samples at t_k reaches the plant at t_k+1: the one-period delay of a real drive.
- Gauss-Seidel: the FMUs step in order, each taking its inputs from the outputs already advanced
  to t_k+1 by the FMUs before it (from the row of t_k for the others).

Speed: each step is the FMI calls and little else: the ctypes entry points, value-reference
arrays and row offsets are bound once into flat tuples; statuses are checked with one compare
per call and turned into FmuCallError by the FMU wrapper only when a call fails. Time is
t0 + k*h, never accumulated.

Unit conversions are part of the source FMU's get: an FMU with outputs that feed inputs in
another unit has its fmi2GetReal wrapped (ConvertingGet), which converts them into the row right
after the FMU has written it, in both algorithms. The loops are the same with or without; an FMU
without conversions keeps its bare ctypes entry point, so a map without any costs nothing extra."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import cached_property
from typing import Any

import numpy as np

from srm_cosim.cosim.observer import DOUBLE, INT32, Observer
from srm_cosim.cosim.system import Conversion, SystemStructure
from srm_cosim.fmi.fmu import FMI2_WARNING, value_references
from srm_cosim.fmi.instance import Instance


class ConvertingGet:
    """An FMU's fmi2GetReal followed by the conversion of its outputs that feed inputs in another
    unit: y = factor * x + offset, vectorised over the FMU's converted columns of the same row.

    Called like the bare entry point (component, value references, count, address), so the
    coupling loops need no second path: the row is the one the address falls into."""

    def __init__(self, get: Callable[..., int], matrix: np.ndarray, conversion: Conversion):
        self.get = get
        self.base = matrix.ctypes.data
        self.row_bytes = matrix.strides[0]
        n = len(conversion.factor)
        self.source = matrix[:, conversion.source_column : conversion.source_column + n]
        self.target = matrix[:, conversion.column : conversion.column + n]
        self.factor = np.array(conversion.factor)
        # most conversions are a pure factor (deg <- rad): no second pass over the row for them
        self.offset = np.array(conversion.offset) if any(conversion.offset) else None

    def __call__(self, component: Any, vrs: Any, count: int, address: int) -> int:
        status = self.get(component, vrs, count, address)
        if status <= FMI2_WARNING:
            row = (address - self.base) // self.row_bytes
            target = self.target[row]
            np.multiply(self.source[row], self.factor, out=target)
            if self.offset is not None:
                np.add(target, self.offset, out=target)
        return status


class FixedStepAlgorithm:
    """Binds the FMUs (in the structure's order) to the rows; `advance` runs steps."""

    def __init__(self, fmus: Sequence[Instance], structure: SystemStructure, observer: Observer, t0: float, h: float):
        self.observer, self.t0, self.h = observer, t0, h
        self.completed = -1  # the last communication point whose outputs are all recorded (-1: none yet)
        # per FMU: (fmu, component, fmi2SetReal, fmi2DoStep, fmi2GetReal or its ConvertingGet, output vrs,
        # count, byte offset)
        self.members: list[tuple[Any, ...]] = []
        self.feeds: list[list[tuple[Any, ...]]] = []  # per FMU: (source index, vrs, count, byte offset)
        self.int_gets: list[tuple[Any, ...]] = []  # (fmu, component, fmi2GetInteger, vrs, count, byte offset)
        for fmu, m in zip(fmus, structure.members):
            comp = fmu.component
            get = fmu.c_get_real if m.conversion is None else ConvertingGet(fmu.c_get_real, observer.real, m.conversion)
            self.members.append(
                (
                    fmu,
                    comp,
                    fmu.c_set_real,
                    fmu.c_do_step,
                    get,
                    value_references(m.output_vrs),
                    len(m.output_vrs),
                    m.column * DOUBLE,
                )
            )
            self.feeds.append(
                [(f.source, value_references(f.input_vrs), len(f.input_vrs), f.column * DOUBLE) for f in m.feeds]
            )
            if m.int_vrs:
                self.int_gets.append(
                    (fmu, comp, fmu.c_get_integer, value_references(m.int_vrs), len(m.int_vrs), m.int_column * INT32)
                )

    def start(self) -> None:
        """Records the outputs at the start time (point 0)."""
        real, integer = self.observer.addresses(0, 0)
        for fmu, comp, _, _, get, vrs, count, offset in self.members:
            fmu.check("fmi2GetReal", get(comp, vrs, count, real[0] + offset))
        for fmu, comp, get, vrs, count, offset in self.int_gets:
            fmu.check("fmi2GetInteger", get(comp, vrs, count, integer[0] + offset))
        self.completed = 0  # only now is the row of the start point complete

    def advance(self, k0: int, k1: int) -> None:
        """Steps k0 .. k1-1, i.e. from t_k0 to t_k1; sets `completed` even when a call fails."""
        raise NotImplementedError


class Jacobi(FixedStepAlgorithm):
    @cached_property
    def _calls(self) -> tuple[list[tuple[Any, ...]], list[tuple[Any, ...]], list[tuple[Any, ...]]]:
        """The flat lists of the set, step and get calls of one step, bound once (a profile that
        changes at every step calls advance once per step)."""
        sets = [
            (fmu, comp, set_, vrs, count, offset)
            for (fmu, comp, set_, *_), feeds in zip(self.members, self.feeds)
            for _, vrs, count, offset in feeds
        ]
        steps = [(fmu, comp, step) for fmu, comp, _, step, *_ in self.members]
        gets = [(fmu, comp, get, vrs, count, offset) for fmu, comp, _, _, get, vrs, count, offset in self.members]
        return sets, steps, gets

    def advance(self, k0: int, k1: int) -> None:
        real, integer = self.observer.addresses(k0, k1)
        sets, steps, gets = self._calls
        int_gets, t0, h, warning = self.int_gets, self.t0, self.h, FMI2_WARNING
        j = 0
        try:
            for j in range(k1 - k0):
                t = t0 + (k0 + j) * h
                now, nxt = real[j], real[j + 1]
                for fmu, comp, set_, vrs, count, offset in sets:
                    status = set_(comp, vrs, count, now + offset)
                    if status > warning:
                        fmu.check("fmi2SetReal", status, t)
                for fmu, comp, step in steps:
                    status = step(comp, t, h, 1)
                    if status > warning:
                        fmu.check("fmi2DoStep", status, t)
                for fmu, comp, get, vrs, count, offset in gets:
                    status = get(comp, vrs, count, nxt + offset)
                    if status > warning:
                        fmu.check("fmi2GetReal", status, t + h)
                for fmu, comp, get, vrs, count, offset in int_gets:
                    status = get(comp, vrs, count, integer[j + 1] + offset)
                    if status > warning:
                        fmu.check("fmi2GetInteger", status, t + h)
        except BaseException:
            self.completed = k0 + j
            raise
        self.completed = k1


class GaussSeidel(FixedStepAlgorithm):
    @cached_property
    def _chain(self) -> list[tuple[Any, ...]]:
        """Per FMU in order: its feeds (from t_k+1 when the source has stepped already), its step
        and its get, bound once."""
        return [
            (
                fmu,
                comp,
                step,
                get,
                vrs,
                count,
                offset,
                [
                    (set_, in_vrs, in_count, in_offset, source < position)
                    for source, in_vrs, in_count, in_offset in self.feeds[position]
                ],
            )
            for position, (fmu, comp, set_, step, get, vrs, count, offset) in enumerate(self.members)
        ]

    def advance(self, k0: int, k1: int) -> None:
        real, integer = self.observer.addresses(k0, k1)
        chain = self._chain
        int_gets, t0, h, warning = self.int_gets, self.t0, self.h, FMI2_WARNING
        j = 0
        try:
            for j in range(k1 - k0):
                t = t0 + (k0 + j) * h
                now, nxt = real[j], real[j + 1]
                for fmu, comp, step, get, vrs, count, offset, feeds in chain:
                    for set_, in_vrs, in_count, in_offset, advanced in feeds:
                        status = set_(comp, in_vrs, in_count, (nxt if advanced else now) + in_offset)
                        if status > warning:
                            fmu.check("fmi2SetReal", status, t)
                    status = step(comp, t, h, 1)
                    if status > warning:
                        fmu.check("fmi2DoStep", status, t)
                    status = get(comp, vrs, count, nxt + offset)
                    if status > warning:
                        fmu.check("fmi2GetReal", status, t + h)
                for fmu, comp, get, vrs, count, offset in int_gets:
                    status = get(comp, vrs, count, integer[j + 1] + offset)
                    if status > warning:
                        fmu.check("fmi2GetInteger", status, t + h)
        except BaseException:
            self.completed = k0 + j
            raise
        self.completed = k1


ALGORITHMS: dict[str, type[FixedStepAlgorithm]] = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel}
