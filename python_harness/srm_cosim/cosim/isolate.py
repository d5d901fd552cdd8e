"""A run whose FMU calls happen in a child process (srm-cosim run --isolate), so that an FMU that
crashes (a segmentation fault, an abort) takes the child with it, not the user's process, and what
was recorded until then is kept.

The observer's matrices (observer.py) are allocated in shared memory before the fork, so every
value an FMU's fmi2GetReal wrote into them is there for the parent whatever becomes of the child.
The columns the FMUs write at every step start as NaN: after a crash, the recorded points are the
rows in which every one of them was written. In the child each FMU's stepping calls (its c_*)
first note in shared memory which FMU and which function they call, which names the FMU that
crashed (one more Python call per FMU call, its cost not measured). The native stepping kernel
calls the FMUs' C functions by itself, past the note, so an isolated run steps in the Python loop
(bit-identical, tests/test_kernel.py) and its Result's notes say so. A child that ends
normally hands its Result (or its SimulationError) back through a pipe. Needs fork: Linux, macOS."""

from __future__ import annotations

import faulthandler
import mmap
import os
import pickle
import signal
from typing import Any

import numpy as np

from srm_cosim.cosim import master as master_module
from srm_cosim.cosim.master import Master, SimulationError, step_count
from srm_cosim.cosim.observer import Observer
from srm_cosim.cosim.results import Result
from srm_cosim.errors import SrmCosimError


class IsolationUnavailable(SrmCosimError, RuntimeError):
    """This platform cannot fork."""


CALLS = ("fmi2Instantiate or the initialization", "fmi2SetReal", "fmi2DoStep", "fmi2GetReal", "fmi2GetInteger")


def _note_calls(names: list[str], note: np.ndarray) -> None:
    """In the child: every member the master opens from now on (any version and kind, through
    master.open_fmu) notes (FMU index, CALLS index) before each of its stepping calls."""

    original = master_module.open_fmu

    def opened(path: Any, instance_name: str = "instance", **options: Any) -> Any:
        index = names.index(instance_name) if instance_name in names else -1
        note[0], note[1] = index, 0
        fmu = original(path, instance_name, **options)
        for code, attribute in enumerate(("c_set_real", "c_do_step", "c_get_real", "c_get_integer"), start=1):
            call = getattr(fmu, attribute)

            def noted(*args: Any, _call: Any = call, _code: int = code) -> int:
                note[0], note[1] = index, _code
                return _call(*args)

            setattr(fmu, attribute, noted)
        return fmu

    master_module.open_fmu = opened


def _shared(shape: tuple[int, int], dtype: Any, keep: list[mmap.mmap]) -> np.ndarray:
    dtype = np.dtype(dtype)
    count = int(np.prod(shape))
    buffer = mmap.mmap(-1, max(count * dtype.itemsize, 1))  # anonymous and shared with children
    keep.append(buffer)
    return np.frombuffer(buffer, dtype=dtype, count=count).reshape(shape)


def _written_columns(master: Master) -> list[tuple[str, list[int]]]:
    """Per FMU in stepping order, the Real columns its fmi2GetReal writes at every point."""
    return [(m.name, list(range(m.column, m.column + len(m.output_vrs)))) for m in master.structure.members]


def _in_the_child(
    master: Master,
    matrices: dict[np.dtype, np.ndarray],
    note: np.ndarray,
    stop_time: float,
    start_time: float,
    write_end: int,
) -> None:
    """The child's run, on the shared matrices, in the Python loop (it notes each call); its Result,
    SimulationError or exception pickled to the parent."""
    # the parent reports a crash, naming the FMU and the call; a Python traceback dump of the
    # child (faulthandler, which pytest and `python -X faulthandler` enable) would only be noise
    faulthandler.disable()
    master.allocate = lambda shape, dtype: matrices[np.dtype(dtype)]
    if master.kernel != "python":
        master.kernel = "python"
        master.notes.append(
            "isolated: the steps ran in the Python loop, which names the FMU of every call "
            "(the native kernel gives the same numbers)"
        )
    _note_calls(list(master.order), note)
    try:
        payload: tuple = ("ok", master.run(stop_time, start_time))
    except SimulationError as exc:
        payload = ("failed", str(exc), exc.result)
    except BaseException as exc:  # noqa: BLE001 - handed to the parent, raised there
        payload = ("raised", exc)
    try:
        data = pickle.dumps(payload)
    except Exception:
        data = pickle.dumps(("raised", RuntimeError(str(payload[-1]))))
    with os.fdopen(write_end, "wb") as out:
        out.write(data)


def run_isolated(master: Master, stop_time: float, start_time: float = 0.0) -> Result:
    """master.run(stop_time, start_time) in a child process; the same Result or SimulationError,
    and a SimulationError with what was recorded if the child dies."""
    if not hasattr(os, "fork"):
        raise IsolationUnavailable("--isolate runs the FMUs in a child process, which needs fork (Linux, macOS)")
    h = master.step_size
    n = step_count(start_time, stop_time, h)
    keep: list[mmap.mmap] = []
    matrices: dict[np.dtype, np.ndarray] = {}

    def allocate(shape: tuple[int, int], dtype: Any) -> np.ndarray:
        array = _shared(shape, dtype, keep)
        matrices[np.dtype(dtype)] = array
        return array

    observer = Observer(master.structure, n, master.decimation, allocate)
    note = _shared((1, 2), np.int32, keep)[0]
    note[:] = -1
    written = _written_columns(master)
    for _, columns in written:
        observer.real[:, columns] = np.nan
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: run, report, and leave without the parent's exit handlers
        os.close(read_end)
        try:
            _in_the_child(master, matrices, note, stop_time, start_time, write_end)
        finally:
            os._exit(0)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as answer:
        data = answer.read()
    _, status = os.waitpid(pid, 0)
    if data:
        payload = pickle.loads(data)
        if payload[0] == "ok":
            return payload[1]
        if payload[0] == "failed":
            raise SimulationError(payload[1], payload[2])
        raise payload[1]
    return _after_a_crash(master, observer, written, note, status, n, start_time)


def _after_a_crash(
    master: Master,
    observer: Observer,
    written: list[tuple[str, list[int]]],
    note: np.ndarray,
    status: int,
    n: int,
    start_time: float,
) -> Result:
    h, d = master.step_size, master.decimation
    how = (
        f"died of signal {os.WTERMSIG(status)} ({signal.Signals(os.WTERMSIG(status)).name})"
        if os.WIFSIGNALED(status)
        else f"ended with exit status {os.WEXITSTATUS(status)} without a result"
    )
    columns = [c for _, cols in written for c in cols]
    rows = observer.rows
    real = observer.real[:rows]
    complete = ~np.isnan(real[:, columns]).any(axis=1) if columns else np.zeros(rows, dtype=bool)
    # the kept rows are filled in order: the recorded points are the complete rows from the first on
    filled = int(np.argmin(complete)) if not complete.all() else rows
    points = [k for k in range(0, n + 1, d)] + ([n] if n % d else [])
    completed = points[filled - 1] if filled else 0
    result = Result(
        start_time + observer.kept_points(completed) * h if filled else np.empty(0),
        observer.signals(completed) if filled else {m.name: {} for m in master.structure.members},
        master.coupling,
        h,
        None,
        list(master.notes),
    )
    t = start_time + completed * h
    index, call = int(note[0]), int(note[1])
    culprit = master.order[index] if 0 <= index < len(master.order) else "an FMU"
    during = f" in {CALLS[call]}" if 0 <= call < len(CALLS) and index >= 0 else ""
    if call == 0 and index >= 0:
        where = "before the first step"
    elif d == 1:
        where = f"in the step from t = {t:.9g} s"
    else:
        where = f"after t = {t:.9g} s (the last recorded point)"
    result.failure = f"{culprit}: the process running the FMUs {how}{during} {where}"
    raise SimulationError(
        f"co-simulation stopped: {result.failure}; kept what was recorded until t = {t:.9g} s", result
    )
