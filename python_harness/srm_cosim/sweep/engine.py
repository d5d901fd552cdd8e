"""The run engine of sweeps and the table: a list of points in, one row per point out.

A point is a Scenario with its FMU parameter overrides, run by drive.run_drive on a Base (the
connection map and the run options every point shares). The engine runs the points in this
process (serial) or on Dask: a distributed.LocalCluster of single-threaded worker processes,
or the cluster of a scheduler address. The FMUs travel to the workers as bytes (a worker
plugin, set up again on a worker that restarts) and are written once per worker process under
their content hash, so each worker extracts an FMU once (fmu.unpacked), not once per run.

Every point's outcome can be kept in a Cache, keyed by a hash of the FMU files' contents, the
map, the run options and the point: a rerun reuses what is there. A point whose FMU fails is a
row with status "failed" and the FMU's message; it never stops the others."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.cosim.connections import ConnectionMap
from srm_cosim.cosim.master import Session, SimulationError
from srm_cosim.drive.run import DriveRun, run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import FmuCallError

CACHE_VERSION = 1  # bump when a cached row's meaning changes
FIGURES = (
    "T_avg",
    "K_pk",
    "K_rms",
    "I_cu",
    "i_peak",
    "speed_error",
    "periods",
    "window",
    "T_min",
    "switching_kHz",
    "fallback_share",
)
FIGURE_UNITS = {
    "T_avg": "N.m",
    "K_pk": "%",
    "K_rms": "%",
    "I_cu": "A",
    "i_peak": "A",
    "speed_error": "rpm",
    "periods": "",
    "window": "s",
    "T_min": "N.m",
    "switching_kHz": "kHz",
    "fallback_share": "",
}
KEEP = ("figures", "traces", "run")  # what a point brings back besides its figures


class SchedulerError(UserError):
    """A Dask scheduler address that cannot be reached or read (a user error)."""


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run of points: `rows` holds the points finished until then."""

    def __init__(self, rows: list[Row]):
        super().__init__("interrupted")
        self.rows = rows


@dataclass(frozen=True)
class Base:
    """What every point of a run shares: the map (its FMU paths on this machine) and the options
    of run_drive."""

    cmap: ConnectionMap
    coupling: str | None = None
    apply_scenario: bool = True
    allow_unit_mismatch: bool = False
    window: tuple[float, float] | None = None


@dataclass
class Point:
    """One run: the scenario, its parameters per FMU name (over the scenario's, as --set), the
    axis values it stands for (the row's columns) and what to bring back: "figures", "traces"
    (the recorded signals, or only `signals` of them, "FMU.VAR") or "run" (the whole DriveRun)."""

    scenario: Scenario
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    values: dict[str, Any] = field(default_factory=dict)
    keep: str = "figures"
    signals: tuple[str, ...] = ()


@dataclass
class Outcome:
    """What running a point gives, wherever it ran."""

    status: str  # "ok" or "failed"
    message: str  # the FMU's message for a failed point; why there are no figures for an ok one
    figures: dict[str, float | None]
    wall_s: float
    worker: str = ""  # host:pid of the process that ran it
    traces: dict[str, dict[str, np.ndarray]] | None = None  # per FMU name, with time
    run: DriveRun | None = None


@dataclass
class Row:
    index: int
    values: dict[str, Any]
    key: str
    outcome: Outcome
    cached: bool = False
    traces_dir: Path | None = None

    @property
    def status(self) -> str:
        return self.outcome.status

    def record(self, figures: Sequence[str] = FIGURES) -> dict[str, Any]:
        """The tidy row: the axes, the figures asked for, wall time, status and message."""
        out: dict[str, Any] = {"point": self.index, **self.values}
        out.update({name: self.outcome.figures.get(name) for name in figures})
        out.update(
            wall_s=self.outcome.wall_s,
            status=self.outcome.status,
            message=self.outcome.message,
            cached=self.cached,
            key=self.key,
        )
        if self.traces_dir is not None:
            out["traces"] = str(self.traces_dir)
        return out


# ---------------------------------------------------------------------------------------- running
def figures_of(run: DriveRun) -> dict[str, float | None]:
    """The figures of merit of a run (None where it has none), as the table reports them."""
    out: dict[str, float | None] = dict.fromkeys(FIGURES)
    f = run.figures
    if f is not None:
        for name in ("T_avg", "K_pk", "K_rms", "I_cu", "i_peak", "speed_error", "periods", "window"):
            out[name] = float(getattr(f, name))
        plant = run.signals_of("plant")
        if plant is not None and run.window is not None and "T_e_min" in plant:
            out["T_min"] = float(np.min(plant["T_e_min"][run.window]))
    out["switching_kHz"] = None if run.switching_hz is None else run.switching_hz / 1e3
    out["fallback_share"] = run.fallback_share
    return out


def _one_line(text: str) -> str:
    return " | ".join(line.strip() for line in text.splitlines() if line.strip())


def execute(
    base: Base, point: Point, paths: Mapping[str, Path] | None = None, session: Session | None = None
) -> Outcome:
    """Runs one point through run_drive; paths: the FMU files per map name on this machine
    (default: the map's own); session: FMU instances kept from the previous points (reset, not
    instantiated again; bit-identical results). An FMU failure, or a value the map or an FMU
    refuses, is a failed Outcome with the message, never an exception."""
    cmap = base.cmap
    if paths is not None:
        fmus = {name: dataclasses.replace(spec, path=Path(paths[name])) for name, spec in cmap.fmus.items()}
        cmap = dataclasses.replace(cmap, fmus=fmus)
    worker = f"{os.uname().nodename}:{os.getpid()}"
    record: dict[str, list[str]] | None = None  # the traces to keep (every signal is recorded: the figures need them)
    if point.keep == "traces" and point.signals:
        record = {}
        for signal in point.signals:
            fmu, _, variable = signal.partition(".")
            record.setdefault(fmu, []).append(variable)
    start = time.perf_counter()
    try:
        run = run_drive(
            point.scenario,
            cmap=cmap,
            coupling=base.coupling,
            overrides=point.overrides,
            progress=False,
            allow_unit_mismatch=base.allow_unit_mismatch,
            apply_scenario=base.apply_scenario,
            window=base.window,
            session=session,
        )
    except SimulationError as exc:
        return Outcome("failed", _one_line(str(exc)), dict.fromkeys(FIGURES), time.perf_counter() - start, worker)
    except FmuCallError as exc:
        return Outcome("failed", exc.brief, dict.fromkeys(FIGURES), time.perf_counter() - start, worker)
    except ValueError as exc:  # MapError, a window, a value the master refuses
        return Outcome("failed", _one_line(str(exc)), dict.fromkeys(FIGURES), time.perf_counter() - start, worker)
    except Exception as exc:  # anything else of this point: its row says what, the others go on
        message = f"{type(exc).__name__}: {_one_line(str(exc))}"
        return Outcome("failed", message, dict.fromkeys(FIGURES), time.perf_counter() - start, worker)
    wall = time.perf_counter() - start
    outcome = Outcome("ok", run.figures_note or "", figures_of(run), wall, worker)
    if point.keep == "traces":
        outcome.traces = {}
        for name in run.result.signals:
            signals = run.result.of(name)
            if record is not None:
                wanted = set(record.get(name, ()))
                if not wanted:
                    continue
                signals = {k: v for k, v in signals.items() if k == "time" or k in wanted}
            outcome.traces[name] = signals
    elif point.keep == "run":
        outcome.run = run
    return outcome


# ----------------------------------------------------------------------- FMUs without a shared FS
def file_hash(path: Path) -> str:
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


_LOCAL_FMUS: dict[str, Path] = {}  # content hash -> this process's copy (one per worker process)


def local_fmu(digest: str, name: str, data: bytes | None, folder: Path | None = None) -> Path:
    """This process's copy of an FMU by content hash, written once (later calls return it)."""
    path = _LOCAL_FMUS.get(digest)
    if path is not None and path.is_file():
        return path
    if data is None:
        raise FileNotFoundError(f"FMU {name} ({digest[:12]}) was not uploaded to this worker")
    if hashlib.sha256(data).hexdigest() != digest:
        raise ValueError(f"FMU {name}: the bytes that arrived do not have the content hash {digest[:12]}")
    root = folder or Path(tempfile.gettempdir())
    target = root / f"srm-cosim-fmus-{os.getpid()}" / digest[:32] / name
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(".part")
    partial.write_bytes(data)
    os.replace(partial, target)  # whole or absent
    _LOCAL_FMUS[digest] = target
    return target


def run_remote(base: Base, points: Sequence[Point], fmu_hashes: Mapping[str, str]) -> list[Outcome]:
    """The task a Dask worker runs: a batch of points on this worker's copies of the FMUs
    (engine_upload.FmuUpload wrote them)."""
    paths = {name: local_fmu(digest, name, None) for name, digest in fmu_hashes.items()}
    session = worker_session()
    return [execute(base, point, paths, session) for point in points]


_WORKER = threading.local()  # a Session per worker thread: FMU instances are not shared across threads


def worker_session() -> Session:
    """This worker thread's Session, kept for all the batches it runs (an FMU is instantiated once
    per worker, then reset for every point: bit-identical results, tests/test_kernel.py)."""
    session = getattr(_WORKER, "session", None)
    if session is None:
        session = _WORKER.session = Session()
    return session


def batch_size(points: int, workers: int, per_worker: int = 4, largest: int = 8) -> int:
    """Points per Dask task: a short run costs about as much as the round trip to the scheduler
    for the next task, so short sweeps go in batches; at least `per_worker` tasks per worker
    keep the workers evenly busy, and at most `largest` points per task keep the progress fine
    and what a Ctrl-C or a lost worker throws away small."""
    return max(1, min(largest, math.ceil(points / (max(1, workers) * per_worker))))


# ----------------------------------------------------------------------------------------- cache
def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value) if f.compare}
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # exact, and NaN/inf survive
    if isinstance(value, np.ndarray):
        return [repr(float(v)) for v in value.ravel()]
    return value


def fmu_hashes(cmap: ConnectionMap) -> dict[str, str]:
    return {name: file_hash(spec.path) for name, spec in cmap.fmus.items()}


def base_identity(base: Base, hashes: Mapping[str, str]) -> dict[str, Any]:
    """What a base contributes to a point's cache key: the FMUs by content, not by path."""
    cmap = base.cmap
    return {
        "version": CACHE_VERSION,
        "fmus": {
            name: {"sha256": hashes[name], "parameters": _jsonable(s.parameters), "inputs": _jsonable(s.inputs)}
            for name, s in cmap.fmus.items()
        },
        "connections": [_jsonable(c) for c in cmap.connections],
        "coupling": [cmap.coupling, cmap.order, _jsonable(cmap.step_size), base.coupling],
        "roles": {role: cmap.fmu_of(role) for role in ("plant", "controller")},
        "options": [base.apply_scenario, base.allow_unit_mismatch, _jsonable(base.window)],
    }


def point_key(identity: Mapping[str, Any], point: Point) -> str:
    text = json.dumps(
        {"base": identity, "scenario": _jsonable(point.scenario), "overrides": _jsonable(point.overrides)},
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _finite(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value


class Cache:
    """Finished points on disk, one JSON file per key (and a folder of trace CSVs when kept)."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)

    def entry(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def traces(self, key: str) -> Path:
        return self.folder / key

    def load(self, key: str, keep: str) -> Outcome | None:
        """The cached outcome; None when absent, unreadable, or without the traces now wanted
        (a kept DriveRun is never cached)."""
        if keep == "run":
            return None
        try:
            data = json.loads(self.entry(key).read_text())
        except (OSError, ValueError):
            return None
        if keep == "traces" and data["status"] == "ok" and not data.get("traces"):
            return None
        figures = {k: (float(v) if isinstance(v, str) else v) for k, v in data["figures"].items()}
        return Outcome(data["status"], data["message"], figures, data["wall_s"], data.get("worker", ""))

    def store(self, key: str, outcome: Outcome) -> Path | None:
        """Writes the outcome (whole or not at all); returns the traces folder when it has traces."""
        from srm_cosim.cosim.results import write_csv

        self.folder.mkdir(parents=True, exist_ok=True)
        folder = None
        if outcome.traces is not None:
            folder = self.traces(key)
            for name, signals in outcome.traces.items():
                write_csv(folder / f"{name}.csv", signals)
        data = {
            "status": outcome.status,
            "message": outcome.message,
            "figures": {k: (repr(v) if isinstance(v, float) else v) for k, v in outcome.figures.items()},
            "wall_s": outcome.wall_s,
            "worker": outcome.worker,
            "traces": folder is not None,
        }
        partial = self.entry(key).with_suffix(".part")
        partial.write_text(json.dumps(data, indent=1))
        os.replace(partial, self.entry(key))
        return folder

    def clear(self) -> int:
        """Removes every entry (--fresh); returns how many there were."""
        import shutil

        n = 0
        if self.folder.is_dir():
            for path in self.folder.iterdir():
                if not _is_key(path.name.removesuffix(".json")):
                    continue  # not ours: a cache folder may be shared with other files
                if path.suffix == ".json":
                    n += 1
                    path.unlink()
                elif path.is_dir():
                    shutil.rmtree(path)
        return n


def _is_key(name: str) -> bool:
    return len(name) == 32 and all(c in "0123456789abcdef" for c in name)


# ---------------------------------------------------------------------------------------- engine
def dashboard_available() -> bool:
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class Stats:
    """How a run of points went: run now, taken from the cache, failed."""

    ran: int = 0
    reused: int = 0
    failed: int = 0


class Engine:
    """Runs points serially in this process, or on Dask.

    scheduler   the address of a running Dask scheduler (else DASK_SCHEDULER_ADDRESS when
                `use_env`, else a LocalCluster)
    workers     local worker processes (default: one per core); one thread each
    serial      run in this process, one point after the other, no Dask
    client      a distributed.Client to use as it is (tests)
    batch       points per Dask task (default: batch_size's choice)
    say         where the engine tells what it starts (stderr by default)"""

    def __init__(
        self,
        *,
        scheduler: str | None = None,
        workers: int | None = None,
        serial: bool = False,
        client: Any = None,
        use_env: bool = True,
        progress: bool = True,
        say: Callable[[str], None] | None = None,
        batch: int | None = None,
    ):
        if scheduler is None and use_env and client is None and not serial:
            scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
        if serial and (scheduler or client is not None):
            raise UserError("a serial run takes no scheduler")
        if workers is not None and workers < 1:
            raise UserError(f"workers: expected a whole number >= 1, got {workers}")
        self.scheduler, self.workers, self.serial = scheduler, workers, serial
        self.progress = progress
        self.batch = batch
        self.say = say or (lambda text: print(f"srm-cosim: {text}", file=sys.stderr))
        self.client = client
        self._own_client = False
        self._cluster: Any = None
        self._uploaded: set[str] = set()
        self.stats = Stats()

    # -------------------------------------------------------------- life cycle
    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def start(self) -> Any:
        """The Dask client, connecting or starting a LocalCluster on first use."""
        if self.client is not None:
            return self.client
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout="30s")
            except (OSError, ValueError) as exc:  # no answer, a refused connection, an address without port
                raise SchedulerError(f"Dask scheduler {self.scheduler}: cannot connect ({exc})") from None
            self.say(f"Dask scheduler {self.scheduler}: {len(self.client.scheduler_info()['workers'])} worker(s)")
        else:
            n = self.workers or os.cpu_count() or 1
            board = dashboard_available()
            self._cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # a free port: another cluster may hold 8787
                silence_logs=40,  # logging.ERROR: a restarted worker is reported by the sweep itself
                preload=["srm_cosim.sweep.worker"],  # Ctrl-C is the sweep's to handle, not each worker's
            )
            self.client = Client(self._cluster)
            where = self.client.dashboard_link if board else "off (install bokeh for it: pip install bokeh)"
            self.say(f"local Dask cluster: {n} worker process(es), 1 thread each; dashboard {where}")
        self._own_client = True
        return self.client

    def close(self) -> None:
        if self._own_client and self.client is not None:
            self.client.close()
            if self._cluster is not None:
                self._cluster.close()
            self.client, self._cluster, self._own_client = None, None, False

    # -------------------------------------------------------------- running
    def run(
        self,
        base: Base,
        points: Sequence[Point],
        *,
        cache: Cache | None = None,
        on_row: Callable[[Row], None] | None = None,
        desc: str = "sweep",
    ) -> list[Row]:
        """Every point's row, in the order of `points`; cached points are not run again.
        on_row: called with each row as it is finished (the cached ones first). Ctrl-C raises
        SweepInterrupted with the rows finished (and cached) until then."""
        hashes = fmu_hashes(base.cmap)
        identity = base_identity(base, hashes)
        keys = [point_key(identity, p) for p in points]
        rows: dict[int, Row] = {}
        stats = self.stats = Stats()
        todo = []
        for i, (point, key) in enumerate(zip(points, keys)):
            found = cache.load(key, point.keep) if cache is not None else None
            if found is not None:
                folder = cache.traces(key) if cache is not None and point.keep == "traces" else None
                rows[i] = Row(i, point.values, key, found, cached=True, traces_dir=folder)
                stats.reused += 1
                stats.failed += found.status != "ok"
                if on_row:
                    on_row(rows[i])
            else:
                todo.append(i)
        if todo and not self.serial:
            self.start()  # before the progress bar: what it starts is said first
        bar = _bar(len(points), len(points) - len(todo), desc, self.progress)
        bar.set_postfix(failed=stats.failed)

        def finished(i: int, outcome: Outcome) -> None:
            folder = cache.store(keys[i], outcome) if cache is not None else None
            rows[i] = Row(i, points[i].values, keys[i], outcome, traces_dir=folder)
            stats.ran += 1
            stats.failed += outcome.status != "ok"
            bar.update(1)
            bar.set_postfix(failed=stats.failed)
            if on_row:
                on_row(rows[i])

        try:
            if self.serial:
                with Session() as session:
                    for i in todo:
                        finished(i, execute(base, points[i], session=session))
            elif todo:
                for i, outcome in self._dask(base, points, todo, keys, hashes):
                    finished(i, outcome)
        except KeyboardInterrupt:
            bar.close()
            raise SweepInterrupted([rows[i] for i in sorted(rows)]) from None
        bar.close()
        return [rows[i] for i in range(len(points))]

    def _dask(
        self, base: Base, points: Sequence[Point], todo: Sequence[int], keys: Sequence[str], hashes: Mapping[str, str]
    ) -> Iterator[tuple[int, Outcome]]:
        from distributed import as_completed

        client = self.start()
        upload = "srm-cosim-fmus-" + hashlib.sha256("".join(sorted(hashes.values())).encode()).hexdigest()[:16]
        if upload not in self._uploaded:
            blobs = {hashes[name]: (spec.path.name, spec.path.read_bytes()) for name, spec in base.cmap.fmus.items()}
            from srm_cosim.sweep.upload import FmuUpload

            client.register_plugin(FmuUpload(blobs), name=upload)
            self._uploaded.add(upload)
        size = self.batch or batch_size(len(todo), len(client.scheduler_info().get("workers", {})))
        futures = {}
        for k in range(0, len(todo), size):
            batch = list(todo[k : k + size])
            digest = hashlib.sha256("".join(keys[i] for i in batch).encode()).hexdigest()[:16]
            key = f"srm-points-{'_'.join(map(str, batch))}-{digest}"
            futures[client.submit(run_remote, base, [points[i] for i in batch], hashes, key=key, pure=False)] = batch
        try:
            for future in as_completed(futures):
                batch = futures[future]
                try:
                    outcomes = future.result()
                except Exception as exc:  # the task itself failed: a worker that died too often, say
                    message = f"{type(exc).__name__}: {_one_line(str(exc))}"
                    outcomes = [Outcome("failed", message, dict.fromkeys(FIGURES), 0.0) for _ in batch]
                yield from zip(batch, outcomes)
        finally:
            pending = [f for f in futures if not f.done()]
            if pending:
                client.cancel(pending)


def _bar(total: int, initial: int, desc: str, show: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="point", disable=not show, leave=False)


def run_points(base: Base, points: Sequence[Point], *, cache: Cache | None = None, **engine: Any) -> list[Row]:
    """One call: the rows of `points` on an Engine made with `engine` (scheduler, workers,
    serial, client, progress) and closed after."""
    with Engine(**engine) as e:
        return e.run(base, points, cache=cache)
