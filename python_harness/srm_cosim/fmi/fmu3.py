"""FMI 3.0 instances through fmpy's FMU3Slave and FMU3Model: what both kinds share (typed
values through the scalar view, values.py; set and get by name; FMU state; the end of an
instance), and the Co-Simulation member the master steps.

The master instantiates a Co-Simulation FMU without Event Mode and without early return
(eventModeUsed = earlyReturnAllowed = false) and steps a fixed grid. An fmi3DoStep that
nevertheless asks for event handling, returns early or asks to terminate is refused: the step
fails with fmi3Error and a message that says which flag came back, at what time, and why the
master cannot go on (FMI 3.0 section 4.2.1)."""

from __future__ import annotations

import ctypes
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from fmpy.fmi3 import FMU3Slave

from srm_cosim.fmi.flat import FlatDescription
from srm_cosim.fmi.fmu import coerce
from srm_cosim.fmi.instance import FMI2_ERROR, FMI2_FATAL, FmuCallError, Instance, address
from srm_cosim.fmi.kinds import Kind
from srm_cosim.fmi.values import Fmi3Values

# the flags of fmi3DoStep, in the order of its arguments (and of the kernel's bits, srm_kernel.h)
FLAGS = ("eventHandlingNeeded", "terminateSimulation", "earlyReturn")
# the FMI 3.0 functions behind the FMI 2.0 names the master's loops report a failure with
CALLS_3 = {
    "fmi2SetReal": "fmi3SetFloat64",
    "fmi2GetReal": "fmi3GetFloat64",
    "fmi2GetInteger": "fmi3GetInt32",
    "fmi2DoStep": "fmi3DoStep",
}


class Fmi3Instance(Instance):
    """What an FMI 3.0 Co-Simulation and Model Exchange instance share. Subclasses create
    `self.fmpy` (instantiated) and then call `_bind()`."""

    calls = CALLS_3

    def __init__(self, path: Path, instance_name: str, md: FlatDescription, kind: Kind, unzipdir: str):
        super().__init__(path, instance_name, md, kind)
        self.unzipdir = unzipdir

    def _log3(self, env: Any, status: int, category: bytes, message: bytes) -> None:
        self._log(status, category, message)

    def _instantiate(self, create: Any) -> None:
        """Runs fmpy's instantiate (given as a closure); a failure becomes FmuCallError."""
        try:
            create()
        except Exception:
            self.fmpy.freeLibrary()
            self.freed = True
            raise FmuCallError(self.name, "fmi3Instantiate", FMI2_ERROR, None, self.messages) from None
        self.component = self.fmpy.component

    def _bind(self) -> None:
        md = self.model_description
        assert isinstance(md, FlatDescription)
        starts = {v.valueReference: v.start for v in md.modelVariables}
        self.values = Fmi3Values(self.fmpy.dll, md.elements, starts, self.messages.append)
        values = self.values

        def get_real(component: Any, vrs: Any, count: int, where: Any) -> int:
            return values.get(component, vrs[:count], address(where))

        def set_real(component: Any, vrs: Any, count: int, where: Any) -> int:
            return values.set(component, vrs[:count], address(where))

        def get_integer(component: Any, vrs: Any, count: int, where: Any) -> int:
            return values.get(component, vrs[:count], address(where), integers=True)

        self.c_get_real, self.c_set_real, self.c_get_integer = get_real, set_real, get_integer

    # ------------------------------------------------------------------ values by name
    def _native(self, name: str) -> tuple[str, int, int, int]:
        """(FMI 3.0 type, value reference, element index, size) of a variable of the view."""
        md = self.model_description
        assert isinstance(md, FlatDescription)
        e = md.elements[self.variable(name).valueReference]
        return e.type, e.vr, e.index, e.size

    def set(self, values: Mapping[str, Any]) -> None:
        """Sets variables by name (an array element: the array, its other elements as they were)."""
        for name, given in values.items():
            var = self.variable(name)
            value = coerce(var, given, self.name)
            kind, vr, index, size = self._native(name)
            if size > 1:
                array = self.values.current[vr]
                array[index] = value
                self._call(f"fmi3Set{kind}({name})", getattr(self.fmpy, f"set{kind}"), [vr], array.tolist())
            elif kind == "String":
                self._call(f"fmi3SetString({name})", self.fmpy.setString, [vr], [str(value).encode()])
            else:
                self._call(f"fmi3Set{kind}({name})", getattr(self.fmpy, f"set{kind}"), [vr], [value])

    def get(self, name: str) -> Any:
        """One variable's value, typed as the view declares it."""
        kind, vr, index, size = self._native(name)
        values = self._call(f"fmi3Get{kind}({name})", getattr(self.fmpy, f"get{kind}"), [vr], size)
        return values[index]

    def get_reals(self, names: Iterable[str]) -> list[float]:
        return [float(self.get(n)) for n in names]

    def set_reals(self, names: Iterable[str], values: Iterable[float]) -> None:
        self.set(dict(zip(names, (float(v) for v in values))))

    def get_integers(self, names: Iterable[str]) -> list[int]:
        return [int(self.get(n)) for n in names]

    # ------------------------------------------------------------------ set-up and end
    def initialize(
        self, parameters: Mapping[str, Any] | None = None, start_time: float = 0.0, stop_time: float | None = None
    ) -> Fmi3Instance:
        """Initialization mode with the start values and parameters, then out of it: a
        Co-Simulation instance is ready to step (Step Mode), a Model Exchange one in Event Mode."""
        self.enter_initialization_mode(start_time, stop_time)
        self.set(parameters or {})
        self._call("fmi3ExitInitializationMode", self.fmpy.exitInitializationMode)
        return self

    def enter_initialization_mode(self, start_time: float, stop_time: float | None) -> None:
        self._call("fmi3EnterInitializationMode", self.fmpy.enterInitializationMode, None, start_time, stop_time)
        self.grid = (start_time, 0.0, 0)

    def reset(self) -> None:
        self._call("fmi3Reset", self.fmpy.reset)
        self.grid = (0.0, 0.0, 0)

    def get_state(self) -> Any:
        return self._call("fmi3GetFMUState", self.fmpy.getFMUState)

    def set_state(self, state: Any) -> None:
        self._call("fmi3SetFMUState", self.fmpy.setFMUState, state)

    def free_state(self, state: Any) -> None:
        self._call("fmi3FreeFMUState", self.fmpy.freeFMUState, state)


class Fmu3(Fmi3Instance):
    """An instantiated FMI 3.0 Co-Simulation FMU (see the module's docstring)."""

    def __init__(self, path: Path, instance_name: str, md: FlatDescription, kind: Kind, unzipdir: str, **options: Any):
        super().__init__(path, instance_name, md, kind, unzipdir)
        assert md.coSimulation is not None
        self.fmpy = FMU3Slave(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        logging_on = bool(options.get("logging_on", False))
        self._instantiate(lambda: self.fmpy.instantiate(loggingOn=logging_on, logMessage=self._log3))
        self._bind()
        step = self.fmpy._functions["fmi3DoStep"]
        flags = [ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool()]
        last = ctypes.c_double()
        pointers = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]

        def do_step(component: Any, t: float, h: float, _no_set_prior: int) -> int:
            status = step(component, t, h, True, *pointers)
            if status > 1 or not (flags[0].value or flags[1].value or flags[2].value):
                return status
            self.refuse_flags(t, [name for name, f in zip(FLAGS, flags) if f.value], last.value)
            return FMI2_ERROR if status < FMI2_FATAL else status

        self.c_do_step = do_step

    def refuse_flags(self, t: float, asked: list[str], last: float) -> None:
        """The message of a step that returned a flag the master does not honour."""
        self.messages.append(
            f"[Error] master: fmi3DoStep from t = {t:.9g} s returned {' and '.join(asked)} "
            f"(last successful time {last:.9g} s); the master steps a fixed grid without Event Mode "
            "or early return (eventModeUsed = earlyReturnAllowed = false), so this FMU cannot go on here"
        )

    def entry_points(self) -> dict[str, int]:
        """The addresses of the FMU's own fmi3SetFloat64, fmi3GetFloat64, fmi3GetInt32 and
        fmi3DoStep, for the native kernel (it steps FMI 3.0 members whose stepped variables are
        Float64 and Int32 scalars: see native_steppable)."""
        names = ("fmi3SetFloat64", "fmi3GetFloat64", "fmi3GetInt32", "fmi3DoStep")
        return {name: ctypes.cast(getattr(self.fmpy.dll, name), ctypes.c_void_p).value or 0 for name in names}


def native_steppable(md: FlatDescription, real_vrs: Iterable[int], int_vrs: Iterable[int]) -> bool:
    """Whether the native kernel can step an FMI 3.0 member whose stepped Real variables are
    real_vrs and Integer ones int_vrs: Float64 and Int32 scalars (their value references are the
    FMU's own), which the kernel passes to fmi3Set/GetFloat64 and fmi3GetInt32 as they are."""
    elements = md.elements
    return all(elements[vr].type == "Float64" and elements[vr].size == 1 for vr in real_vrs) and all(
        elements[vr].type == "Int32" and elements[vr].size == 1 for vr in int_vrs
    )
