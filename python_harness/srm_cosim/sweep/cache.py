"""Finished points kept on disk, and the keys they are kept under.

A point's key is a hash of what decides its outcome: the FMU files by content (not by path), the
map, the run options (base_identity), the scenario and the point's FMU parameters (point_key).
A PointCache keeps one JSON file per key, and a folder of trace CSVs when the point kept them."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.cosim.connections import ConnectionMap
from srm_cosim.cosim.results import write_csv
from srm_cosim.sweep.points import Base, Outcome, Point

CACHE_VERSION = 1  # bump when a cached row's meaning changes


# ------------------------------------------------------------------------------------ keys
def file_hash(path: Path) -> str:
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def fmu_hashes(cmap: ConnectionMap) -> dict[str, str]:
    return {name: file_hash(spec.path) for name, spec in cmap.fmus.items()}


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


def _is_key(name: str) -> bool:
    return len(name) == 32 and all(c in "0123456789abcdef" for c in name)


# ----------------------------------------------------------------------------------- cache
class PointCache:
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
