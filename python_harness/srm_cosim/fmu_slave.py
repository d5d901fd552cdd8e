"""One FMI 2.0 Co-Simulation instance, called through its shared library with preallocated
buffers (fmpy loads the library and reads the model description; the hot calls are direct).
Every returned status is checked here; a failure raises FmuCallError with the FMU's messages."""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
FMI2_WARNING = 1
_UNPACKED: dict[tuple[str, int, int], str] = {}   # (path, size, mtime) -> folder, one unzip per process


def unpacked(path: Path) -> str:
    """Extracts an FMU once per process and file version (FMUs are read-only once unpacked)."""
    stat = path.stat()
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
    folder = _UNPACKED.get(key)
    if folder is None or not Path(folder, "modelDescription.xml").exists():
        folder = _UNPACKED[key] = extract(str(path))
    return folder


class FmuCallError(RuntimeError):
    """An FMI call returned Discard, Error or Fatal."""

    def __init__(self, instance: str, function: str, status: int, time: float | None, messages: list[str]):
        when = f" at t = {time:.9g} s" if time is not None else ""
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        text = f"{instance}: {function} returned fmi2{label}{when}"
        if messages:
            text += "\n  " + "\n  ".join(messages[-5:])
        super().__init__(text)
        self.instance, self.function, self.status, self.time = instance, function, status, time
        self.messages = list(messages)


@dataclass
class RealBuffer:
    """Value references and values of a fixed list of Real variables, allocated once."""
    names: list[str]
    vr: Any = field(repr=False)
    raw: Any = field(repr=False)
    values: np.ndarray = field(repr=False)

    @classmethod
    def of(cls, names: list[str], refs: list[int]) -> "RealBuffer":
        vr = (ctypes.c_uint * max(1, len(refs)))(*refs)
        raw = (ctypes.c_double * max(1, len(refs)))()
        values = np.ctypeslib.as_array(raw)[:len(refs)]
        return cls(list(names), vr, raw, values)


class FmuSlave:
    """An instantiated FMU. Parameters: the .fmu path and the instance name."""

    def __init__(self, path: str | Path, instance_name: str, *, logging_on: bool = False):
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"FMU '{path}' does not exist (expected a .fmu file)")
        self.path = path
        self.name = instance_name
        self.model_description = read_model_description(str(path))
        if self.model_description.fmiVersion != "2.0" or self.model_description.coSimulation is None:
            raise ValueError(f"FMU '{path}' is not an FMI 2.0 Co-Simulation FMU")
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.unzipdir = unpacked(path)
        self.messages: list[str] = []
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        cs = self.model_description.coSimulation
        self._fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=self.unzipdir,
                              modelIdentifier=cs.modelIdentifier, instanceName=instance_name)
        try:
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        except Exception:
            raise FmuCallError(instance_name, "fmi2Instantiate", 3, None, self.messages) from None
        self.component = self._fmu.component
        dll = self._fmu.dll
        self._get_real = dll.fmi2GetReal
        self._set_real = dll.fmi2SetReal
        self._do_step = dll.fmi2DoStep
        self._do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        self._do_step.restype = ctypes.c_int
        for fn in (self._get_real, self._set_real):
            fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
            fn.restype = ctypes.c_int
        self.time: float | None = None
        self.freed = False

    def _log(self, env, name, status, category, message) -> None:
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        self.messages.append(f"[{label}] {category.decode(errors='replace')}: {message.decode(errors='replace')}")

    def _check(self, function: str, status: int) -> int:
        if status > FMI2_WARNING:
            raise FmuCallError(self.name, function, status, self.time, self.messages)
        return status

    def _call(self, function: str, fn, *args):
        try:
            return fn(*args)
        except FmuCallError:
            raise
        except Exception:
            raise FmuCallError(self.name, function, 3, self.time, self.messages) from None

    # ------------------------------------------------------------------ set-up
    def variable(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"{self.name}: no variable named '{name}'") from None

    def set_values(self, values: dict[str, Any]) -> None:
        """Sets start values or parameters by name (any type)."""
        for name, value in values.items():
            var = self.variable(name)
            vr = [var.valueReference]
            if var.type == "Real":
                value = float(value)
                if not math.isfinite(value):
                    raise ValueError(f"{self.name}.{name}: expected a finite number, got {value}")
                self._call(f"fmi2SetReal({name})", self._fmu.setReal, vr, [value])
            elif var.type in ("Integer", "Enumeration"):
                self._call(f"fmi2SetInteger({name})", self._fmu.setInteger, vr, [int(value)])
            elif var.type == "Boolean":
                self._call(f"fmi2SetBoolean({name})", self._fmu.setBoolean, vr, [bool(value)])
            else:
                self._call(f"fmi2SetString({name})", self._fmu.setString, vr, [str(value)])

    def get_value(self, name: str) -> Any:
        var = self.variable(name)
        getter = {"Real": self._fmu.getReal, "Integer": self._fmu.getInteger, "Enumeration": self._fmu.getInteger,
                  "Boolean": self._fmu.getBoolean, "String": self._fmu.getString}[var.type]
        return self._call(f"get({name})", getter, [var.valueReference])[0]

    def initialize(self, start_time: float, parameters: dict[str, Any], stop_time: float | None = None) -> None:
        """setupExperiment, parameters, initialization mode: the FMU is then ready to step."""
        self._call("fmi2SetupExperiment", self._fmu.setupExperiment, None, start_time, stop_time)
        self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)
        self.set_values(parameters)
        self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)
        self.time = start_time

    # ------------------------------------------------------------------ hot path
    def real_buffer(self, names: Iterable[str]) -> RealBuffer:
        names = list(names)
        return RealBuffer.of(names, [self.variable(n).valueReference for n in names])

    def get_real(self, buf: RealBuffer) -> None:
        status = self._get_real(self.component, buf.vr, len(buf.names), buf.raw)
        if status > FMI2_WARNING:
            self._check("fmi2GetReal", status)

    def set_real(self, buf: RealBuffer) -> None:
        status = self._set_real(self.component, buf.vr, len(buf.names), buf.raw)
        if status > FMI2_WARNING:
            self._check("fmi2SetReal", status)

    def do_step(self, t: float, h: float) -> None:
        self.time = t
        status = self._do_step(self.component, t, h, 1)
        if status > FMI2_WARNING:
            self._check("fmi2DoStep", status)

    # ------------------------------------------------------------------ end
    def close(self) -> None:
        if self.freed:
            return
        try:
            self._fmu.terminate()
        except Exception:
            pass  # after an error terminate may be refused; free in any case
        self._fmu.freeInstance()
        self.freed = True
