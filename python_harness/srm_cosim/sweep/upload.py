"""The FMUs of a sweep on Dask workers that share no file system with the client: a worker
plugin that carries their bytes and writes them once into each worker's local directory, when
the worker starts and again when it restarts after a crash (Dask re-runs plugins on new
workers).

Dask takes only a subclass of distributed.WorkerPlugin, and distributed is an optional, heavy
dependency that importing the engine must not import: the plugin's work is FmuFiles, and the
plugin class, FmuUpload (FmuFiles and WorkerPlugin), is made on first use (fmu_upload). A worker
unpickling a plugin finds FmuUpload here by name, as pickle looks classes up."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from srm_cosim.sweep.execute import local_fmu


class FmuFiles:
    """blobs: content hash -> (file name, bytes) of each FMU; setup writes them on a worker."""

    idempotent = True  # registered again with the same FMUs: nothing to do

    def __init__(self, blobs: Mapping[str, tuple[str, bytes]]):
        self.blobs = dict(blobs)

    def setup(self, worker: Any) -> None:
        for digest, (name, data) in self.blobs.items():
            local_fmu(digest, name, data, Path(worker.local_directory))


@functools.cache
def plugin_class() -> type:
    """FmuUpload: FmuFiles as a distributed.WorkerPlugin, made once."""
    from distributed import WorkerPlugin  # the optional, heavy dependency: only when a cluster gets FMUs

    return type("FmuUpload", (FmuFiles, WorkerPlugin), {"__module__": __name__, "__doc__": FmuFiles.__doc__})


def fmu_upload(blobs: Mapping[str, tuple[str, bytes]]) -> Any:
    """The worker plugin that carries these FMUs to every worker."""
    return plugin_class()(blobs)


def __getattr__(name: str) -> Any:
    # FmuUpload exists once distributed is imported: made here on first use (by fmu_upload, or by pickle on a worker)
    if name == "FmuUpload":
        return plugin_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
