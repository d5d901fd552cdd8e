"""Units of the harness: the FMUs work in SI (rad, rad/s, s); people talk rpm and degrees.
Every conversion goes through here, so a factor is written once."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

RAD_PER_S_PER_RPM = math.pi / 30.0  # 1 rpm = 2 pi rad per 60 s


def rpm_to_rad_per_s(speed_rpm: float) -> float:
    return speed_rpm * RAD_PER_S_PER_RPM


def rad_per_s_to_rpm(omega: float) -> float:
    return omega * 30.0 / math.pi


def rad_per_s_array_to_rpm(omega: ArrayLike) -> np.ndarray:
    return np.asarray(omega, dtype=float) * 30.0 / math.pi
