"""The native stepping kernel under the master (fmu_src/host/srm_kernel.c, docs/master.md): the
Jacobi and Gauss-Seidel loops of algorithm.py in C, calling the FMUs' fmi2SetReal / fmi2DoStep /
fmi2GetReal / fmi2GetInteger through the same function pointers fmpy loaded, on the same
components and the same recording rows. Python stays the orchestrator: it loads and instantiates
the FMUs, applies scenario inputs between runs of steps, and turns a failing status into the
FmuCallError its own loop raises.

The kernel is a host-native library (locations.kernel_path). `available()` says whether it loads
here and, if not, why; the master then steps in Python and notes it in the Result."""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from functools import cache
from typing import Any

import numpy as np

from srm_cosim.cosim.algorithm import FixedStepAlgorithm
from srm_cosim.cosim.observer import Observer
from srm_cosim.cosim.system import SystemStructure
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu3 import FLAGS, Fmu3
from srm_cosim.fmi.instance import Instance
from srm_cosim.locations import kernel_path

ABI = 2  # SRM_KERNEL_ABI of srm_kernel.h
KERNELS = ("native", "python")
CALLS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal", "fmi2GetInteger")  # SRM_CALL_* order

_vrs = ctypes.POINTER(ctypes.c_uint)
_doubles = ctypes.POINTER(ctypes.c_double)


class _Feed(ctypes.Structure):
    _fields_ = [("source", ctypes.c_size_t), ("column", ctypes.c_size_t), ("vrs", _vrs), ("count", ctypes.c_size_t)]


class _Member(ctypes.Structure):
    _fields_ = [
        ("component", ctypes.c_void_p),
        ("set_real", ctypes.c_void_p),
        ("get_real", ctypes.c_void_p),
        ("get_integer", ctypes.c_void_p),
        ("do_step", ctypes.c_void_p),
        ("output_vrs", _vrs),
        ("output_count", ctypes.c_size_t),
        ("column", ctypes.c_size_t),
        ("int_vrs", _vrs),
        ("int_count", ctypes.c_size_t),
        ("int_column", ctypes.c_size_t),
        ("feeds", ctypes.POINTER(_Feed)),
        ("feed_count", ctypes.c_size_t),
        ("conv_count", ctypes.c_size_t),
        ("conv_source", ctypes.c_size_t),
        ("conv_column", ctypes.c_size_t),
        ("factor", _doubles),
        ("offset", _doubles),
        ("has_offset", ctypes.c_int),
        ("fmi3", ctypes.c_int),
        ("set_float64", ctypes.c_void_p),
        ("get_float64", ctypes.c_void_p),
        ("get_int32", ctypes.c_void_p),
        ("do_step3", ctypes.c_void_p),
    ]


class _System(ctypes.Structure):
    _fields_ = [
        ("members", ctypes.POINTER(_Member)),
        ("member_count", ctypes.c_size_t),
        ("gauss_seidel", ctypes.c_int),
        ("t0", ctypes.c_double),
        ("h", ctypes.c_double),
        ("steps", ctypes.c_long),
        ("decimation", ctypes.c_long),
        ("rows", ctypes.c_long),
        ("real", _doubles),
        ("real_width", ctypes.c_size_t),
        ("integer", ctypes.POINTER(ctypes.c_int)),
        ("int_width", ctypes.c_size_t),
    ]


class _Outcome(ctypes.Structure):
    _fields_ = [
        ("completed", ctypes.c_long),
        ("status", ctypes.c_int),
        ("call", ctypes.c_int),
        ("member", ctypes.c_long),
        ("step", ctypes.c_long),
        ("flags", ctypes.c_int),
        ("last_time", ctypes.c_double),
    ]


class KernelUnavailable(UserError):
    """The native kernel was asked for by name but does not load here (a user error of
    `--kernel native`: the CLI prints it in one line)."""


@cache
def _load(path: str) -> tuple[Any, str | None]:
    """(the library, None), or (None, why it cannot be used); once per process and path."""
    try:
        library = ctypes.CDLL(path)
        library.srm_kernel_abi.restype = ctypes.c_int
        library.srm_kernel_abi.argtypes = []
        abi = library.srm_kernel_abi()
        if abi != ABI:
            return None, f"{path} has kernel ABI {abi}, this package expects {ABI} (rebuild: make fmus)"
        advance = library.srm_kernel_advance
        advance.restype = ctypes.c_int
        advance.argtypes = [ctypes.POINTER(_System), ctypes.c_long, ctypes.c_long, ctypes.POINTER(_Outcome)]
        return advance, None
    except (OSError, AttributeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return None, f"{path} does not load: {reason}"


def available() -> tuple[bool, str]:
    """Whether the native kernel loads here, and if not why (for the Result's notes)."""
    path = kernel_path()
    if not path.is_file():
        return False, f"no native kernel at {path} (make fmus builds it)"
    advance, reason = _load(str(path))
    return advance is not None, reason or ""


def choose(kernel: str | None) -> tuple[str, str | None]:
    """The kernel a run uses for `kernel` ("native", "python", or None: native when available)
    and, when native was not available, the note that says so. "native" when it does not load
    is a KernelUnavailable naming why."""
    if kernel is not None and kernel not in KERNELS:
        raise UserError(f"kernel: expected one of {', '.join(KERNELS)}, got {kernel!r}")
    if kernel == "python":
        return "python", None
    ok, reason = available()
    if ok:
        return "native", None
    if kernel == "native":
        raise KernelUnavailable(f"kernel native: {reason}")
    return "python", f"stepped by the Python loop: the native kernel is not available ({reason})"


def _address(function: Any) -> int:
    address = ctypes.cast(function, ctypes.c_void_p).value
    assert address is not None
    return address


def _as(array: Any, pointer: Any) -> Any:
    return ctypes.cast(array, pointer)


class NativeAlgorithm(FixedStepAlgorithm):
    """Jacobi or Gauss-Seidel stepped by the native kernel. The start point is recorded by the
    Python code (FixedStepAlgorithm.start); `advance` runs the kernel over the steps and raises
    the FmuCallError of the failing call as the Python loops do."""

    gauss_seidel = 0

    def __init__(self, fmus: Sequence[Instance], structure: SystemStructure, observer: Observer, t0: float, h: float):
        super().__init__(fmus, structure, observer, t0, h)
        advance, reason = _load(str(kernel_path()))
        if advance is None:
            raise KernelUnavailable(f"kernel native: {reason}")
        self._advance = advance
        self.fmus = list(fmus)
        keep: list[Any] = []  # every array the structures point into, alive as long as they are
        members = (_Member * max(1, len(fmus)))()
        for j, (fmu, m) in enumerate(zip(fmus, structure.members)):
            _, _, _, _, _, out_vrs, out_count, _ = self.members[j]
            feeds = (_Feed * max(1, len(m.feeds)))()
            for f_slot, feed, (_, vrs, count, _) in zip(feeds, m.feeds, self.feeds[j]):
                f_slot.source, f_slot.column, f_slot.vrs, f_slot.count = feed.source, feed.column, _as(vrs, _vrs), count
                keep.append(vrs)
            int_vrs = (ctypes.c_uint * max(1, len(m.int_vrs)))(*m.int_vrs)
            slot = members[j]
            slot.component = fmu.component
            if isinstance(fmu, Fmu3):  # its own functions, which the kernel calls the FMI 3.0 way
                slot.fmi3 = 1
                entry = fmu.entry_points()
                slot.set_float64, slot.get_float64 = entry["fmi3SetFloat64"], entry["fmi3GetFloat64"]
                slot.get_int32, slot.do_step3 = entry["fmi3GetInt32"], entry["fmi3DoStep"]
            else:
                slot.set_real = _address(fmu.c_set_real)
                slot.get_real = _address(fmu.c_get_real)
                slot.get_integer = _address(fmu.c_get_integer)
                slot.do_step = _address(fmu.c_do_step)
            slot.output_vrs, slot.output_count, slot.column = _as(out_vrs, _vrs), out_count, m.column
            slot.int_vrs, slot.int_count, slot.int_column = _as(int_vrs, _vrs), len(m.int_vrs), m.int_column
            slot.feeds, slot.feed_count = _as(feeds, ctypes.POINTER(_Feed)), len(m.feeds)
            keep += [out_vrs, int_vrs, feeds]
            if m.conversion is not None:
                c = m.conversion
                factor = (ctypes.c_double * len(c.factor))(*c.factor)
                offset = (ctypes.c_double * len(c.offset))(*c.offset)
                slot.conv_count, slot.conv_source, slot.conv_column = len(c.factor), c.source_column, c.column
                # numpy adds the offsets only when one is not zero (ConvertingGet): so does the kernel
                slot.factor, slot.offset = _as(factor, _doubles), _as(offset, _doubles)
                slot.has_offset = int(any(c.offset))
                keep += [factor, offset]
        real, integer = observer.real, observer.integer
        assert real.flags.c_contiguous and integer.flags.c_contiguous and integer.dtype == np.int32
        self._system = _System(
            _as(members, ctypes.POINTER(_Member)),
            len(fmus),
            self.gauss_seidel,
            t0,
            h,
            observer.steps,
            observer.decimation,
            observer.rows,
            real.ctypes.data_as(_doubles),
            real.shape[1],
            integer.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
            integer.shape[1],
        )
        self._keep = (keep, members, real, integer)
        self._outcome = _Outcome()

    def advance(self, k0: int, k1: int) -> None:
        outcome = self._outcome
        status = self._advance(ctypes.byref(self._system), k0, k1, ctypes.byref(outcome))
        self.completed = outcome.completed
        if status:
            call = CALLS[outcome.call]
            t = self.t0 + outcome.step * self.h  # the Python loops' time of the failing call
            fmu = self.fmus[outcome.member]
            if outcome.flags and isinstance(fmu, Fmu3):
                fmu.refuse_flags(
                    t, [name for bit, name in enumerate(FLAGS) if outcome.flags >> bit & 1], outcome.last_time
                )
            fmu.check(call, status, t + self.h if call in CALLS[2:] else t)


class NativeJacobi(NativeAlgorithm):
    gauss_seidel = 0


class NativeGaussSeidel(NativeAlgorithm):
    gauss_seidel = 1


NATIVE: dict[str, type[FixedStepAlgorithm]] = {"jacobi": NativeJacobi, "gauss-seidel": NativeGaussSeidel}
