"""Recorded signals: the Result of a run (numpy arrays per FMU), and CSV on disk in the FMPy /
FMI cross-check layout (time first, then the variables, names quoted as in the model
description)."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from srm_cosim.errors import SrmCosimError


@dataclass
class Result:
    """What a run recorded: the time of each kept point and, per FMU, its signals there."""

    time: np.ndarray
    signals: dict[str, dict[str, np.ndarray]]
    coupling: str
    step_size: float
    failure: str | None = None
    notes: list[str] = field(default_factory=list)
    kernel: str = "python"  # what stepped the run: "native" (the C kernel) or "python" (the master's loop)

    def __getitem__(self, key: str) -> np.ndarray:
        fmu, var = key.split(".", 1)
        return self.signals[fmu][var]

    def of(self, fmu: str) -> dict[str, np.ndarray]:
        """One FMU's signals with `time`, in the layout the metrics and plots take."""
        return {"time": self.time, **self.signals[fmu]}

    def write_csv(self, out_dir: str | Path, prefix: str = "") -> list[Path]:
        """One CSV per FMU, FMPy layout: time first, names as in its model description."""
        return [write_csv(Path(out_dir) / f"{prefix}{fmu}.csv", self.of(fmu)) for fmu in self.signals]


class SimulationError(SrmCosimError, RuntimeError):
    """An FMU failed during the run; `result` holds everything recorded until then."""

    def __init__(self, message: str, result: Result):
        super().__init__(message)
        self.result = result


class Recorder:
    """Collects one row per recorded step into a preallocated array, growing when needed."""

    def __init__(self, names: list[str], capacity: int = 1024):
        self.names = ["time", *names]
        self._data = np.empty((max(capacity, 1), len(self.names)))
        self.rows = 0

    def append(self, time: float, values: np.ndarray) -> None:
        if self.rows == len(self._data):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        row = self._data[self.rows]
        row[0] = time
        row[1:] = values
        self.rows += 1

    def array(self) -> np.ndarray:
        return self._data[: self.rows]

    def signals(self) -> dict[str, np.ndarray]:
        data = self.array()
        return {name: data[:, k] for k, name in enumerate(self.names)}


def write_csv(path: str | Path, signals: dict[str, np.ndarray]) -> Path:
    """Writes `time` first, then every other signal, with quoted headers."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = ["time"] + [n for n in signals if n != "time"]
    columns = np.column_stack([np.asarray(signals[n], dtype=float) for n in names])
    with path.open("w", newline="") as f:
        # LF like the rows below (csv's default header end is CRLF, which mixed the two)
        writer = csv.writer(f, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n")
        writer.writerow(names)
        # shortest round-trip reprs, as before; tolist() and map() spare a float() and a generator
        # per value (the file of a 1 s run is 260 000 values: 25 % faster)
        f.writelines([",".join(map(repr, row)) + "\n" for row in columns.tolist()])
    return path
