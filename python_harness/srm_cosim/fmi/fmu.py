"""One FMI 2.0 Co-Simulation instance, the only FMU wrapper of the harness, the tests and the
benchmarks: a context manager with typed get/set by name (after FMPy's `_FMU2`), a fixed time
grid, FMU state, and the raw ctypes entry points the master's hot loop calls without a wrapper.

fmpy extracts the FMU (into the extraction cache, fmi/cache.py), reads its model description and
loads its library; every status that comes back is checked here, and a failure raises
FmuCallError with what the FMU logged."""

from __future__ import annotations

import ctypes
import math
import os
import zipfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from fmpy import platform as HOST_PLATFORM
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.model_description import ModelDescription, ScalarVariable

from srm_cosim.errors import UserError
from srm_cosim.fmi.archive import ArchiveError, check_archive, check_xml
from srm_cosim.fmi.cache import cached_extraction, temporary_extraction
from srm_cosim.fmi.flat import scalar_view
from srm_cosim.fmi.instance import (  # noqa: F401 (FmuCallError, RealBuffer, STATUS_NAMES: imported from here too)
    FMI2_ERROR,
    FMI2_FATAL,
    FMI2_WARNING,
    STATUS_NAMES,
    FmuCallError,
    Instance,
    RealBuffer,
)
from srm_cosim.fmi.kinds import CO_SIMULATION, MODEL_EXCHANGE, Kind, offered

_UNPACKED: dict[tuple[str, int, int], str] = {}  # one look-up of the cache per process and file version
_RESOLVED: dict[str, str] = {}  # absolute path -> resolved path, per process
_UNPACKED_FOR: dict[str, dict[tuple[str, int, int], str]] = {}  # the same, for another platform's binaries
_DESCRIBED: dict[tuple[str, int, int], ModelDescription] = {}


def file_key(path: str | Path) -> tuple[str, int, int]:
    """A file version: its resolved path, size and modification time (what the caches key on).
    One stat; the path is resolved once per process (a stat per folder of it)."""
    absolute = os.path.abspath(path)
    stat = os.stat(absolute)
    resolved = _RESOLVED.get(absolute)
    if resolved is None:
        resolved = _RESOLVED[absolute] = str(Path(absolute).resolve())
    return resolved, stat.st_size, stat.st_mtime_ns


def _known(memo: dict[tuple[str, int, int], Any], path: Path) -> Any:
    """What a per-process memo holds for this version of the file, else None (also for no file)."""
    try:
        return memo.get(file_key(path))
    except OSError:
        return None


class FmuFileError(UserError):
    """A file that is not a readable FMU (no such file, not a zip, no valid model description)."""


def _readable(path: Path) -> Path:
    if not path.is_file():
        raise FmuFileError(f"FMU '{path}' does not exist (expected a .fmu file)")
    if not zipfile.is_zipfile(path):
        raise FmuFileError(f"FMU '{path}' is not a zip archive (expected an .fmu file)")
    return path


def _extraction(path: Path, platform: str) -> str:
    try:
        try:
            entry = cached_extraction(path, platform)
        except OSError:  # a cache that cannot be written (a read-only home): this process's own copy
            entry = None
        return str(entry if entry is not None else temporary_extraction(path, platform))
    except ArchiveError:  # a hostile archive, refused before extraction: its own message
        raise
    except Exception as exc:  # zipfile's errors, OSError, fmpy's plain Exception for an illegal member path
        raise FmuFileError(f"FMU '{path}' cannot be extracted: {exc}") from None


def unpacked(path: str | Path, platform: str = HOST_PLATFORM) -> str:
    """The folder an FMU is extracted to, with what runs on `platform` (this one by default): the
    model description, that platform's binaries and the resources. Taken from the extraction cache
    shared between processes (fmi/cache.py), once per process and file version; read-only."""
    path = Path(path)
    memo = _UNPACKED if platform == HOST_PLATFORM else _UNPACKED_FOR.setdefault(platform, {})
    folder = _known(memo, path)
    if folder is None or not os.path.exists(os.path.join(folder, "modelDescription.xml")):
        key = file_key(_readable(path))
        folder = memo[key] = _extraction(path, platform)
    return folder


def _reason(exc: Exception) -> str:
    """One line of why a model description was refused: fmpy's validator lists its problems."""
    problems = [str(p) for p in getattr(exc, "problems", None) or []]
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        return f"{problems[0].splitlines()[0]}{more}"
    if isinstance(exc, KeyError):  # fmpy resolving a reference (ModelStructure, derivative=) to no variable
        return f"it refers to value reference {exc.args[0]!r}, which no variable has"
    lines = [line for line in str(exc).splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__


def _checked_description(path: Path) -> None:
    """The archive and its modelDescription.xml as fmi/archive.py wants them, before fmpy reads
    the description with lxml's defaults (no entity may reach them, nor a bomb)."""
    check_archive(path, "FMU")
    with zipfile.ZipFile(path) as archive:
        if "modelDescription.xml" not in archive.namelist():
            return  # fmpy says so, as before
        data = archive.read("modelDescription.xml")
    check_xml(data, f"FMU '{path}': modelDescription.xml")


def model_description(path: str | Path) -> ModelDescription:
    """An FMU's model description as scalars (fmi/flat.py: an FMI 3.0 one flattened, its arrays
    as elements), read once per process and file version; the archive and the XML are checked
    first (fmi/archive.py), a hostile one refused with ArchiveError."""
    path = Path(path)
    md = _known(_DESCRIBED, path)
    if md is None:
        key = file_key(_readable(path))
        _checked_description(path)
        try:
            md = _DESCRIBED[key] = scalar_view(read_model_description(str(path)))
        except Exception as exc:  # fmpy raises plain Exceptions, lxml its own, zipfile KeyError
            reason = _reason(exc)
            raise FmuFileError(f"FMU '{path}' has no valid modelDescription.xml: {reason}") from None
    return md


def coerce(var: ScalarVariable, value: Any, owner: str = "") -> float | int | bool | str:
    """A value for a variable, as its declared type takes it; a value that is not of that type
    (a word for a Real, 2.5 for an Integer, NaN) is a ValueError naming the variable."""
    label = f"{owner}.{var.name}" if owner else var.name
    kind = var.type
    try:
        if kind == "Real" and not isinstance(value, bool):
            number = float(value)
            if math.isfinite(number):
                return number
        elif kind in ("Integer", "Enumeration") and not isinstance(value, bool):
            number = float(value)
            if number.is_integer():
                return int(number)
        elif kind == "Boolean":
            if isinstance(value, bool) or value in (0, 1):
                return bool(value)
            if str(value).lower() in ("true", "false"):
                return str(value).lower() == "true"
        elif kind == "String":
            return str(value)
    except (TypeError, ValueError):
        pass
    expected = {
        "Real": "a finite number",
        "Integer": "a whole number",
        "Enumeration": "a whole number",
        "Boolean": "true or false",
    }.get(kind, "a value")
    raise UserError(f"{label}: expected {expected} ({kind}), got {value!r}")


def value_references(refs: Iterable[int]) -> ctypes.Array:
    """A C array of value references (at least one slot, so an empty list is a valid pointer)."""
    refs = list(refs)
    return (ctypes.c_uint * max(1, len(refs)))(*refs)


def _bind(function: Any, argtypes: list[Any]) -> Callable[..., int]:
    function.argtypes = argtypes
    function.restype = ctypes.c_int
    return function


_ARRAY_CALL = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
# per fmpy class: (name, argnames, argtypes, restype) of each fmi2 function, as fmpy binds them
_FUNCTION_TABLES: dict[type, list[tuple[str, Any, Any, Any]]] = {}


def _load_tabled(fmu: Any, load: Callable[[], None]) -> None:
    """fmpy's function table of an FMI 2.0 instance, worked out once per process and class: fmpy
    inspects the signatures of its fmi2 methods at every instantiation (about 1.5 ms, a third of
    the plant's set-up); the first instance does it as fmpy does (`load`), the others take the
    same names, argument and result types from that table."""
    table = _FUNCTION_TABLES.get(type(fmu))
    functions = getattr(fmu, "_functions", None)
    if table is None or functions is None:  # the first instance, or an fmpy without the table
        load()
        if functions is not None:
            _FUNCTION_TABLES[type(fmu)] = [
                (name, getattr(f, "argnames", None), f.argtypes, f.restype) for name, f in functions.items()
            ]
        return
    for name, argnames, argtypes, restype in table:
        function = getattr(fmu.dll, name)
        function.argnames, function.argtypes, function.restype = argnames, argtypes, restype
        functions[name] = function


class FMU2SlaveTabled(FMU2Slave):
    """fmpy's FMU2Slave with its function table bound once per process (_load_tabled). (Named
    FMU2...: fmpy picks the FMI version of the functions it binds by the class name.)"""

    def _loadFunctions(self) -> None:
        _load_tabled(self, super()._loadFunctions)


class FMU2ModelTabled(FMU2Model):
    """fmpy's FMU2Model, the same way."""

    def _loadFunctions(self) -> None:
        _load_tabled(self, super()._loadFunctions)


class Fmu(Instance):
    """An instantiated FMI 2.0 CS FMU, freed by close() or at the end of a `with` block (and the
    base of the FMI 2.0 Model Exchange member, me.py: `model_exchange`, which steps it).

    Parameters:
        path            the .fmu file
        instance_name   the instance name passed to fmi2Instantiate (and shown in errors)
        logging_on      fmi2Instantiate's loggingOn: debug messages are kept in `messages`
        unzipdir        an unpacked copy to load instead of the shared extraction (tests corrupt one)
        guid            the GUID to pass instead of the model description's (tests pass a wrong one)
    """

    def __init__(
        self,
        path: str | Path,
        instance_name: str = "instance",
        *,
        logging_on: bool = False,
        unzipdir: str | Path | None = None,
        guid: str | None = None,
        model_exchange: bool = False,
    ):
        md = model_description(path)
        interface = md.modelExchange if model_exchange else md.coSimulation
        kind = Kind("2.0", MODEL_EXCHANGE if model_exchange else CO_SIMULATION, offered(md))
        if md.fmiVersion != "2.0" or interface is None:
            raise UserError(f"FMU '{path}' is not an {kind.label} FMU")
        super().__init__(Path(path), instance_name, md, kind)
        self.unzipdir = str(unzipdir) if unzipdir is not None else unpacked(self.path)
        self._logger = fmi2CallbackLoggerTYPE(self._log2)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self.fmpy = (FMU2ModelTabled if model_exchange else FMU2SlaveTabled)(
            guid=guid or md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=interface.modelIdentifier,
            instanceName=instance_name,
        )
        try:
            self.fmpy.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        except Exception:
            self.fmpy.freeLibrary()
            self.freed = True
            raise FmuCallError(instance_name, "fmi2Instantiate", FMI2_ERROR, None, self.messages) from None
        self.component = self.fmpy.component
        dll = self.fmpy.dll
        # the hot-path entry points: direct ctypes calls on preallocated buffers, no checks
        self.c_get_real = _bind(dll.fmi2GetReal, _ARRAY_CALL)
        self.c_set_real = _bind(dll.fmi2SetReal, _ARRAY_CALL)
        self.c_get_integer = _bind(dll.fmi2GetInteger, _ARRAY_CALL)
        if not model_exchange:
            self.c_do_step = _bind(dll.fmi2DoStep, [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int])

    def _log2(self, env: Any, name: bytes, status: int, category: bytes, message: bytes) -> None:
        self._log(status, category, message)

    def last_successful_time(self) -> float | None:
        try:
            return float(self.fmpy.getRealStatus(2))  # fmi2LastSuccessfulTime
        except Exception:
            return None

    def setup_experiment(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        self._call("fmi2SetupExperiment", self.fmpy.setupExperiment, None, start_time, stop_time)
        self.grid = (start_time, 0.0, 0)

    def enter_initialization_mode(self) -> None:
        self._call("fmi2EnterInitializationMode", self.fmpy.enterInitializationMode)

    def exit_initialization_mode(self) -> None:
        self._call("fmi2ExitInitializationMode", self.fmpy.exitInitializationMode)

    def initialize(
        self, parameters: Mapping[str, Any] | None = None, start_time: float = 0.0, stop_time: float | None = None
    ) -> Fmu:
        """setupExperiment, start values and parameters, initialization mode: ready to step."""
        self.setup_experiment(start_time, stop_time)
        self.enter_initialization_mode()
        self.set(parameters or {})
        self.exit_initialization_mode()
        return self

    def reset(self) -> None:
        self._call("fmi2Reset", self.fmpy.reset)
        self.grid = (0.0, 0.0, 0)

    # ------------------------------------------------------------------ values by name
    def set(self, values: Mapping[str, Any]) -> None:
        """Sets variables of any type by name; a Real must be a finite number."""
        for name, given in values.items():
            var = self.variable(name)
            vr = [var.valueReference]
            value = coerce(var, given, self.name)
            if var.type == "Real":
                self._call(f"fmi2SetReal({name})", self.fmpy.setReal, vr, [value])
            elif var.type in ("Integer", "Enumeration"):
                self._call(f"fmi2SetInteger({name})", self.fmpy.setInteger, vr, [value])
            elif var.type == "Boolean":
                self._call(f"fmi2SetBoolean({name})", self.fmpy.setBoolean, vr, [value])
            else:
                self._call(f"fmi2SetString({name})", self.fmpy.setString, vr, [value])

    def get(self, name: str) -> Any:
        """One variable's value, typed as declared (a String comes back as bytes, as from fmpy)."""
        var = self.variable(name)
        getter = {
            "Real": self.fmpy.getReal,
            "Integer": self.fmpy.getInteger,
            "Enumeration": self.fmpy.getInteger,
            "Boolean": self.fmpy.getBoolean,
            "String": self.fmpy.getString,
        }[var.type]
        return self._call(f"get({name})", getter, [var.valueReference])[0]

    def get_reals(self, names: Iterable[str]) -> list[float]:
        return list(self._call("fmi2GetReal", self.fmpy.getReal, self.refs(names)))

    def set_reals(self, names: Iterable[str], values: Iterable[float]) -> None:
        self._call("fmi2SetReal", self.fmpy.setReal, self.refs(names), [float(v) for v in values])

    def get_integers(self, names: Iterable[str]) -> list[int]:
        return list(self._call("fmi2GetInteger", self.fmpy.getInteger, self.refs(names)))

    # ------------------------------------------------------------------ FMU state
    def get_state(self) -> Any:
        return self._call("fmi2GetFMUstate", self.fmpy.getFMUstate)

    def set_state(self, state: Any) -> None:
        self._call("fmi2SetFMUstate", self.fmpy.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        self._call("fmi2FreeFMUstate", self.fmpy.freeFMUstate, state)

    def serialize_state(self, state: Any) -> bytes:
        return bytes(self._call("fmi2SerializeFMUstate", self.fmpy.serializeFMUstate, state))

    def deserialize_state(self, blob: bytes) -> Any:
        return self._call("fmi2DeSerializeFMUstate", self.fmpy.deSerializeFMUstate, blob)
