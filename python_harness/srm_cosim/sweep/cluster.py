"""The engine's Dask client: one given as it is, one connected to a running scheduler, or a
distributed.LocalCluster of single-threaded worker processes started on first use; and the
upload of a run's FMUs to its workers (upload.py's worker plugin), once per set of FMUs.

dask and distributed are the optional `sweep` extra, and heavy: this module imports them only
in the functions that need them, so that importing the engine (a serial run) does not."""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import logging
import os
from collections.abc import Callable, Iterator, Mapping
from typing import Any

from srm_cosim.cosim.connections import ConnectionMap
from srm_cosim.errors import UserError
from srm_cosim.sweep.upload import fmu_upload


class SchedulerError(UserError):
    """A Dask scheduler address that cannot be reached or read (a user error)."""


class MissingExtra(UserError):
    """An optional dependency a command needs is not installed (a user error, exit 2)."""


def require_dask() -> None:
    """A cluster run needs dask and distributed (the `sweep` extra): MissingExtra in one line
    naming the extra, said before the sweep changes anything on disk."""
    missing = []
    for module in ("dask", "distributed"):
        try:
            found = importlib.util.find_spec(module) is not None
        except ValueError:  # a module entry set to None: as good as not installed
            found = False
        if not found:
            missing.append(module)
    if missing:
        raise MissingExtra(
            f"srm-cosim sweep runs its points on Dask, and {' and '.join(missing)} "
            f"{'is' if len(missing) == 1 else 'are'} not installed: "
            "pip install 'srm-cosim[sweep]', or run the points here, one by one, with --serial"
        )


def dashboard_available() -> bool:
    """The Dask dashboard needs bokeh (the `dashboard` extra)."""
    return importlib.util.find_spec("bokeh") is not None


class Cluster:
    """scheduler: the address of a running Dask scheduler, else a LocalCluster of `workers`
    processes (default: one per core); client: a distributed.Client to use as it is (tests);
    say: where it tells what it starts."""

    def __init__(self, scheduler: str | None, workers: int | None, client: Any, say: Callable[[str], None]):
        self.scheduler, self.workers, self.say = scheduler, workers, say
        self.client = client
        self._own_client = False
        self._local: Any = None
        self._uploaded: set[str] = set()

    def start(self) -> Any:
        """The Dask client, connecting or starting a LocalCluster on first use."""
        if self.client is not None:
            return self.client
        from distributed import Client, LocalCluster  # the optional, heavy dependency: only when a cluster is used

        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout="30s")
            except (OSError, ValueError) as exc:  # no answer, a refused connection, an address without port
                raise SchedulerError(f"Dask scheduler {self.scheduler}: cannot connect ({exc})") from None
            self.say(f"Dask scheduler {self.scheduler}: {len(self.client.scheduler_info()['workers'])} worker(s)")
        else:
            n = self.workers or os.cpu_count() or 1
            self._local = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # a free port: another cluster may hold 8787
                silence_logs=40,  # logging.ERROR: a restarted worker is reported by the sweep itself
                preload=["srm_cosim.sweep.worker"],  # Ctrl-C is the sweep's to handle, not each worker's
            )
            self.client = Client(self._local)
            off = "off (install bokeh for it: pip install bokeh)"
            board = self.client.dashboard_link if dashboard_available() else off
            self.say(f"local Dask cluster: {n} worker process(es), 1 thread each; dashboard {board}")
        self._own_client = True
        return self.client

    def worker_count(self) -> int:
        return len(self.start().scheduler_info().get("workers", {}))

    def upload(self, cmap: ConnectionMap, hashes: Mapping[str, str]) -> None:
        """The map's FMUs to every worker, as bytes (a worker plugin: a worker that joins or
        restarts gets them too); once per set of FMU contents."""
        name = "srm-cosim-fmus-" + hashlib.sha256("".join(sorted(hashes.values())).encode()).hexdigest()[:16]
        if name in self._uploaded:
            return
        blobs = {hashes[fmu]: (spec.path.name, spec.path.read_bytes()) for fmu, spec in cmap.fmus.items()}
        self.start().register_plugin(fmu_upload(blobs), name=name)
        self._uploaded.add(name)

    def close(self) -> None:
        if self._own_client and self.client is not None:
            with _quiet_teardown():
                self.client.close()
                if self._local is not None:
                    self._local.close()
            self.client, self._local, self._own_client = None, None, False


@contextlib.contextmanager
def _quiet_teardown() -> Iterator[None]:
    """While a cluster of ours shuts down (after a Ctrl-C its comms close under it), tornado's event
    loop may log a callback's error with its traceback ("Exception in callback ..."): teardown noise,
    not a fault of the sweep, whose own outcome the caller reports."""
    log = logging.getLogger("tornado.application")
    level = log.level
    log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        log.setLevel(level)
