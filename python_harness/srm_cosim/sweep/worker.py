"""Preloaded into the worker processes of the engine's local cluster (distributed's `preload`):
a terminal's Ctrl-C reaches the whole process group, and the workers leave it to the sweep,
which cancels its tasks and closes the cluster (a worker stopped by SIGINT on its own would
print a traceback and be restarted by its nanny, only to be closed)."""

from __future__ import annotations

import signal
import threading
from typing import Any


def dask_setup(worker: Any) -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
