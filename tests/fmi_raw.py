"""Every fmi2 function of an FMU's shared library through raw ctypes, with the arguments an
importer might pass, NULL pointers included: what the call-sequence matrix (test_call_matrix.py)
drives. One Library per FMU file; one RawInstance per fmi2Instantiate."""

from __future__ import annotations

import ctypes
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from srm_cosim.fmi.fmu import unpacked

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
# fmi2StatusKind
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED = range(4)
# the bits of FmuCallState (fmu_src/common/fmi2_cs.h), the first member of a snapshot
CALL_STATE_NAMES = {1: "instantiated", 2: "initializationMode", 4: "stepComplete", 8: "terminated", 16: "error"}

P = ctypes.c_void_p
SIZE = ctypes.c_size_t
INT = ctypes.c_int
DBL = ctypes.c_double
PROTOTYPES: dict[str, tuple[Any, list[Any]]] = {
    "fmi2GetTypesPlatform": (ctypes.c_char_p, []),
    "fmi2GetVersion": (ctypes.c_char_p, []),
    "fmi2Instantiate": (P, [ctypes.c_char_p, INT, ctypes.c_char_p, ctypes.c_char_p, P, INT, INT]),
    "fmi2FreeInstance": (None, [P]),
    "fmi2SetDebugLogging": (INT, [P, INT, SIZE, P]),
    "fmi2SetupExperiment": (INT, [P, INT, DBL, DBL, INT, DBL]),
    "fmi2EnterInitializationMode": (INT, [P]),
    "fmi2ExitInitializationMode": (INT, [P]),
    "fmi2Terminate": (INT, [P]),
    "fmi2Reset": (INT, [P]),
    **{f"fmi2{a}{t}": (INT, [P, P, SIZE, P]) for a in ("Get", "Set") for t in ("Real", "Integer", "Boolean", "String")},
    "fmi2GetFMUstate": (INT, [P, P]),
    "fmi2SetFMUstate": (INT, [P, P]),
    "fmi2FreeFMUstate": (INT, [P, P]),
    "fmi2SerializedFMUstateSize": (INT, [P, P, P]),
    "fmi2SerializeFMUstate": (INT, [P, P, P, SIZE]),
    "fmi2DeSerializeFMUstate": (INT, [P, P, SIZE, P]),
    "fmi2GetDirectionalDerivative": (INT, [P, P, SIZE, P, SIZE, P, P]),
    "fmi2SetRealInputDerivatives": (INT, [P, P, SIZE, P, P]),
    "fmi2GetRealOutputDerivatives": (INT, [P, P, SIZE, P, P]),
    "fmi2DoStep": (INT, [P, DBL, DBL, INT]),
    "fmi2CancelStep": (INT, [P]),
    "fmi2GetStatus": (INT, [P, INT, P]),
    "fmi2GetRealStatus": (INT, [P, INT, P]),
    "fmi2GetIntegerStatus": (INT, [P, INT, P]),
    "fmi2GetBooleanStatus": (INT, [P, INT, P]),
    "fmi2GetStringStatus": (INT, [P, INT, P]),
}


@dataclass
class Var:
    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String
    causality: str
    variability: str
    start: Any


@dataclass
class Library:
    """An FMU's linux64 library loaded with every fmi2 function typed, and its variables."""

    path: Path
    guid: str
    resources: str
    step: float  # a step size every FMU of ours takes (the controller's Ts)
    variables: list[Var]
    lib: Any = None
    messages: list[str] = field(default_factory=list)

    @classmethod
    def load(cls, fmu: Path) -> Library:
        folder = Path(unpacked(fmu))
        md = read_model_description(str(folder / "modelDescription.xml"))
        model_id = md.coSimulation.modelIdentifier
        variables = [
            Var(v.name, v.valueReference, v.type, v.causality, v.variability, v.start) for v in md.modelVariables
        ]
        step = float(md.defaultExperiment.stepSize) if md.defaultExperiment else 1e-4
        for v in variables:
            if v.name == "Ts":
                step = float(v.start)
        library = cls(fmu, md.guid, (folder / "resources").as_uri(), step, variables)
        library.lib = ctypes.CDLL(str(folder / "binaries" / "linux64" / f"{model_id}.so"))
        for name, (restype, argtypes) in PROTOTYPES.items():
            function = getattr(library.lib, name)
            function.restype = restype
            function.argtypes = argtypes
        library._logger = fmi2CallbackLoggerTYPE(library._log)  # kept alive with the library
        library.callbacks = fmi2CallbackFunctions()
        library.callbacks.logger = library._logger
        return library

    def _log(self, env: Any, name: bytes, status: int, category: bytes, message: bytes) -> None:
        self.messages.append(f"[{STATUS[status]}] {message.decode(errors='replace')}")

    def __getattr__(self, name: str) -> Any:
        if name.startswith("fmi2"):
            return getattr(self.lib, name)
        raise AttributeError(name)

    def instantiate(self) -> RawInstance:
        c = self.fmi2Instantiate(
            b"matrix", 1, self.guid.encode(), self.resources.encode(), ctypes.addressof(self.callbacks), 0, 0
        )
        assert c, f"{self.path.name}: fmi2Instantiate failed: {self.messages}"
        return RawInstance(self, c)

    def first(self, type_: str, causality: str | None = None, variability: str | None = None) -> Var | None:
        for v in self.variables:
            if v.type == type_ and causality in (None, v.causality) and variability in (None, v.variability):
                return v
        return None


def vrs(*refs: int) -> ctypes.Array:
    return (ctypes.c_uint * len(refs))(*refs)


@dataclass
class RawInstance:
    lib: Library
    c: int
    time: float = 0.0
    freed: bool = False

    def call(self, name: str, *args: Any) -> Any:
        return getattr(self.lib, name)(self.c, *args)

    def free(self) -> None:
        if not self.freed:
            self.lib.fmi2FreeInstance(self.c)
            self.freed = True

    def call_state(self) -> str:
        """The instance's call-sequence state, read through the public API: a serialized FMU
        state's payload starts with it (FmuSnapshot.call_state, fmu_src/common/fmi2_cs.h).
        Leaves the instance as it was (the state functions are legal in every state)."""
        state = ctypes.c_void_p()
        assert self.call("fmi2GetFMUstate", ctypes.byref(state)) == OK
        size = ctypes.c_size_t()
        assert self.call("fmi2SerializedFMUstateSize", state, ctypes.byref(size)) == OK
        buf = (ctypes.c_char * size.value)()
        assert self.call("fmi2SerializeFMUstate", state, buf, size.value) == OK
        assert self.call("fmi2FreeFMUstate", ctypes.byref(state)) == OK
        blob = bytes(buf)
        guid_length = struct.unpack_from("<I", blob, 8)[0]
        (bits,) = struct.unpack_from("<i", blob, 16 + guid_length)
        return CALL_STATE_NAMES.get(bits, f"corrupt({bits})")

    # ---------------------------------------------------------------- driving to a state
    def setup(self, start: float = 0.0) -> int:
        self.time = start
        return self.call("fmi2SetupExperiment", 0, 0.0, start, 0, 0.0)

    def step(self) -> int:
        status = self.call("fmi2DoStep", self.time, self.lib.step, 1)
        if status <= WARNING:
            self.time += self.lib.step
        return status

    def drive_to(self, state: str, start: float = 0.0) -> None:
        """From instantiated to `state` by the legal path (error: a step from the wrong time),
        the experiment starting at `start`."""
        order = ["instantiated", "initializationMode", "stepComplete", "terminated"]
        if state in order:
            target = order.index(state)
            if target >= 1:
                assert self.setup(start) == OK and self.call("fmi2EnterInitializationMode") == OK
            if target >= 2:
                assert self.call("fmi2ExitInitializationMode") == OK, self.lib.messages
            if target >= 3:
                assert self.call("fmi2Terminate") == OK
        elif state == "error":
            self.drive_to("stepComplete", start)
            assert self.call("fmi2DoStep", start + 1.0, self.lib.step, 1) == ERROR
        else:
            raise ValueError(state)
        assert self.call_state() == state, (state, self.call_state())
