"""The FMUs of a sweep on Dask workers that share no file system with the client: a worker
plugin that carries their bytes and writes them once into each worker's local directory, when
the worker starts and again when it restarts after a crash (Dask re-runs plugins on new
workers). Apart from engine.py so that importing the engine does not import distributed."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from distributed import WorkerPlugin

from srm_cosim.sweep.engine import local_fmu


class FmuUpload(WorkerPlugin):
    """blobs: content hash -> (file name, bytes) of each FMU."""

    idempotent = True

    def __init__(self, blobs: Mapping[str, tuple[str, bytes]]):
        self.blobs = dict(blobs)

    def setup(self, worker: Any) -> None:
        for digest, (name, data) in self.blobs.items():
            local_fmu(digest, name, data, Path(worker.local_directory))
