"""A run whose FMU calls happen in a child process (srm-cosim run --isolate), so that an FMU that
crashes (a segmentation fault, an abort) takes the child with it, not the user's process, and what
was recorded until then is kept.

The observer's matrices (observer.py) are allocated in shared memory before the fork, so every
value an FMU's fmi2GetReal wrote into them is there for the parent whatever becomes of the child.
The columns the FMUs write at every step start as NaN: after a crash, the recorded points are the
rows in which every one of them was written. In the child each FMU's stepping calls (its c_*)
first note in shared memory which FMU and which function they call, which names the FMU that
crashed (one more Python call per FMU call and a count of the calls: some 0.3 to 0.5 us a call).
The native stepping kernel calls the FMUs' C functions by itself, past the note, so an isolated
run steps in the Python loop (bit-identical, tests/test_kernel.py) and its Result's notes say so.
A child that ends normally hands its Result (or its SimulationError) back through a pipe. Needs fork: Linux, macOS.

The limits of a misbehaving FMU that only a parent can enforce (limits.py) live here: with a call
timeout the parent waits with a deadline, and a call that has not returned when the deadline of
its start passes (the child counts its calls in the shared note) has the child killed (SIGKILL);
with a memory limit the child caps its address space (RLIMIT_AS) at what it had when it started
plus the limit, so an allocation beyond fails in the child, not in the user's process."""

from __future__ import annotations

import faulthandler
import mmap
import os
import pickle
import select
import signal
import time
from typing import Any

import numpy as np

from srm_cosim.cosim.observer import Observer, step_count
from srm_cosim.cosim.results import Result, SimulationError
from srm_cosim.errors import SrmCosimError

# `master` below is a master.Master, which imports this module (a run with a call timeout or a
# memory limit comes here by itself): typed by what it is, not by the import
Master = Any


class IsolationUnavailable(SrmCosimError, RuntimeError):
    """This platform cannot fork."""


CALLS = ("fmi2Instantiate or the initialization", "fmi2SetReal", "fmi2DoStep", "fmi2GetReal", "fmi2GetInteger")
# the set-up calls the child notes by name too (Instance._call's function names), after CALLS
SETUP = (
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2Reset",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
)
NAMES = (*CALLS, *SETUP)
POLL = 0.02  # s between the parent's looks at the child's calls when a call timeout is set


def _note_setup(fmu: Any, index: int, note: memoryview) -> None:
    """In the child: the FMU's set-up calls through Instance._call note (FMU index, NAMES index)."""
    call = fmu._call

    def noted(function: str, *args: Any) -> Any:
        name = function.split("(", 1)[0]
        note[0], note[1] = index, len(CALLS) + SETUP.index(name) if name in SETUP else 0
        note[2] += 1
        return call(function, *args)

    fmu._call = noted


def _note_calls(master: Master, names: list[str], note: memoryview) -> None:
    """In the child: every member the master opens from now on (any version and kind, through
    Master.open) notes (FMU index, CALLS index) before each of its stepping calls and counts
    its calls (note[2], which the parent watches for a call timeout)."""

    original = master.open

    def opened(path: Any, instance_name: str = "instance", **options: Any) -> Any:
        index = names.index(instance_name) if instance_name in names else -1
        note[0], note[1] = index, 0
        fmu = original(path, instance_name, **options)
        for code, attribute in enumerate(("c_set_real", "c_do_step", "c_get_real", "c_get_integer"), start=1):
            call = getattr(fmu, attribute)

            def noted(*args: Any, _call: Any = call, _code: int = code) -> int:
                note[0], note[1] = index, _code
                note[2] += 1
                return _call(*args)

            setattr(fmu, attribute, noted)
        _note_setup(fmu, index, note)
        return fmu

    master.open = opened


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
    note: memoryview,
    stop_time: float,
    start_time: float,
    write_end: int,
) -> None:
    """The child's run, on the shared matrices, in the Python loop (it notes each call); its Result,
    SimulationError or exception pickled to the parent."""
    # the parent reports a crash, naming the FMU and the call; a Python traceback dump of the
    # child (faulthandler, which pytest and `python -X faulthandler` enable) would only be noise
    faulthandler.disable()
    master.in_child = True
    _cap_memory(master)
    master.allocate = lambda shape, dtype: matrices[np.dtype(dtype)]
    if master.kernel != "python":
        master.kernel = "python"
        master.notes.append(
            "isolated: the steps ran in the Python loop, which names the FMU of every call "
            "(the native kernel gives the same numbers)"
        )
    _note_calls(master, list(master.order), note)
    try:
        payload: tuple = ("ok", master.run(stop_time, start_time))
    except SimulationError as exc:
        payload = ("failed", str(exc) + _memory_hint(master), exc.result)
    except MemoryError:
        payload = ("memory",)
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
    # (FMU index, call, calls made) as a memoryview of C ints: a noted call costs ~0.1 us, not a
    # numpy scalar's ~0.5 us
    note = memoryview(_shared((1, 3), np.int32, keep).data).cast("B").cast("i")
    note[0] = note[1] = note[2] = -1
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
    data, status, overran = _wait(pid, read_end, note, master.limits.call_timeout)
    if overran:
        how = f"was killed: the call did not return within {master.limits.call_timeout:g} s (call_timeout)"
        return _after_a_crash(master, observer, written, note, how, n, start_time)
    if data:
        payload = pickle.loads(data)
        if payload[0] == "ok":
            return payload[1]
        if payload[0] == "failed":
            raise SimulationError(payload[1], payload[2])
        if payload[0] == "memory":
            how = f"ran out of memory (MemoryError) under its memory limit of {master.limits.memory_limit:g} MB"
            return _after_a_crash(master, observer, written, note, how, n, start_time)
        raise payload[1]
    return _after_a_crash(master, observer, written, note, _death(status), n, start_time)


def _death(status: int) -> str:
    if os.WIFSIGNALED(status):
        return f"died of signal {os.WTERMSIG(status)} ({signal.Signals(os.WTERMSIG(status)).name})"
    return f"ended with exit status {os.WEXITSTATUS(status)} without a result"


def _wait(pid: int, read_end: int, note: memoryview, timeout: float | None) -> tuple[bytes, int, bool]:
    """The child's answer, its wait status, and whether it was killed for a call that overran
    `timeout` s (None: no deadline). A call's deadline runs from the parent's first look at it."""
    chunks: list[bytes] = []
    seen, since, overran = int(note[2]), time.monotonic(), False
    while True:
        ready, _, _ = select.select([read_end], [], [], POLL if timeout is not None else None)
        if ready:
            chunk = os.read(read_end, 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
            continue
        now, calls = time.monotonic(), int(note[2])
        if calls != seen:
            seen, since = calls, now
        elif timeout is not None and now - since > timeout:
            os.kill(pid, signal.SIGKILL)
            overran = True
            break
    os.close(read_end)
    _, status = os.waitpid(pid, 0)
    return b"".join(chunks), status, overran


def _vm(field: str) -> int | None:
    """This process's VmSize or VmPeak [bytes] (Linux: /proc/self/status; None elsewhere)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _cap_memory(master: Master) -> None:
    """In the child: RLIMIT_AS at the address space it has now plus memory_limit MB."""
    limit = master.limits.memory_limit
    if limit is None:
        return
    import resource

    size = _vm("VmSize")
    if size is None:
        master.notes.append("memory_limit: not enforced here (no /proc/self/status to measure the child by)")
        return
    master.memory_base = size
    cap = size + int(limit * 2**20)
    resource.setrlimit(resource.RLIMIT_AS, (cap, resource.getrlimit(resource.RLIMIT_AS)[1]))


def _memory_hint(master: Master) -> str:
    """In the child, after a failure under a memory limit: whether the child came near it."""
    limit, base, peak = master.limits.memory_limit, master.memory_base, _vm("VmPeak")
    if limit is None or base is None or peak is None or peak - base < 0.75 * limit * 2**20:
        return ""
    return (
        f"; the process running the FMUs had grown by {(peak - base) / 2**20:.0f} MB of its memory limit of "
        f"{limit:g} MB (memory_limit): the allocation that failed was likely refused by the limit"
    )


def _after_a_crash(
    master: Master,
    observer: Observer,
    written: list[tuple[str, list[int]]],
    note: memoryview,
    how: str,
    n: int,
    start_time: float,
) -> Result:
    """The SimulationError of a child that gave no result (`how` it ended), with the complete rows."""
    h, d = master.step_size, master.decimation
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
    during = f" in {NAMES[call]}" if 0 <= call < len(NAMES) and index >= 0 else ""
    if (call == 0 or call >= len(CALLS)) and index >= 0:
        where = "before the first step"
    elif d == 1:
        where = f"in the step from t = {t:.9g} s"
    else:
        where = f"after t = {t:.9g} s (the last recorded point)"
    result.failure = f"{culprit}: the process running the FMUs {how}{during} {where}"
    raise SimulationError(
        f"co-simulation stopped: {result.failure}; kept what was recorded until t = {t:.9g} s", result
    )
