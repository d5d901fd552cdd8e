"""The machine's geometry as the harness needs it: phases and rotor poles, read from the machine
data an FMU carries (resources/machine_data.txt, docs/machine-data-format.md), and the angles
and times that follow from them (electrical period, stroke, run length, plot window)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import unpacked
from srm_cosim.machine.speed import RAD_PER_S_PER_RPM

MACHINE_DATA = Path("resources") / "machine_data.txt"


class GeometryError(UserError):
    """Machine data whose header does not give the geometry."""


@dataclass(frozen=True)
class Geometry:
    phases: int
    rotor_poles: int

    @property
    def electrical_period(self) -> float:
        """One rotor pole pitch [rad mech]: 2 pi / Nr."""
        return 2 * math.pi / self.rotor_poles

    @property
    def half_pitch(self) -> float:
        """S [rad mech]: unaligned to aligned."""
        return math.pi / self.rotor_poles

    @property
    def stroke(self) -> float:
        """The angle between two phases' positions [rad mech]: 2 pi / (m Nr)."""
        return 2 * math.pi / (self.phases * self.rotor_poles)

    def period_time(self, speed_rpm: float) -> float:
        """One electrical period at a speed [s]."""
        return self.electrical_period / (speed_rpm * RAD_PER_S_PER_RPM)

    @classmethod
    def from_machine_data(cls, path: str | Path) -> Geometry:
        """Reads the `phases` and `rotor_poles` records of a machine-data file's header (the
        records before the first axis); the C loader checks the rest when an FMU loads it."""
        path = Path(path)
        found: dict[str, int] = {}
        with path.open(encoding="ascii", errors="replace") as f:
            for number, line in enumerate(f, start=1):
                words = line.split("#", 1)[0].split()
                if not words:
                    continue
                if words[0] in ("axis", "table", "end"):
                    break
                if words[0] in ("phases", "rotor_poles"):
                    try:
                        found[words[0]] = int(words[1])
                    except (IndexError, ValueError):
                        raise GeometryError(f"{path}:{number}: expected '{words[0]} <whole number>'") from None
        missing = [k for k in ("phases", "rotor_poles") if found.get(k, 0) < 1]
        if missing:
            raise GeometryError(f"{path}: no positive {' and '.join(missing)} record before the first axis")
        return cls(found["phases"], found["rotor_poles"])

    @classmethod
    def of_fmu(cls, fmu: str | Path) -> Geometry | None:
        """The geometry of the machine data an FMU ships, or None if it ships none."""
        path = Path(unpacked(Path(fmu))) / MACHINE_DATA
        return cls.from_machine_data(path) if path.is_file() else None


def default_stop_time(period_time: float, periods: int = 12, minimum: float = 0.2, step: float = 1e-4) -> float:
    """The run-length rule of `run` and `table`: `periods` electrical periods (of period_time
    seconds), at least `minimum`, on the step grid."""
    return round(max(minimum, periods * period_time) / step) * step


def plot_window(theta: np.ndarray, steady: slice, period: float, periods: int = 2) -> slice:
    """The first `periods` electrical periods (of `period` rad) of the steady window, by angle.

    theta holds the angle at the END of each step, as in metrics.steady_window."""
    start = steady.start
    begin = theta[start - 1] if start > 0 else theta[0] - (theta[1] - theta[0])
    end = int(np.searchsorted(theta, begin + periods * period + 1e-12, side="right"))
    return slice(start, max(start + 1, min(steady.stop, end)))
