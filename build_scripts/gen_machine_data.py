#!/usr/bin/env python3
"""Generates a srm-machine-data v1 file (docs/machine-data-format.md) for the SRM FMUs.

Two sources: the analytic Torrey-type model of machine-model.md (default), or a user's
psi(theta, i) and T(theta, i) grid from a long-format CSV (FEA or measurement, `--from-csv`).
Every table is computed from one magnetisation model per source, so psi, T and the energies
stay consistent; inversions are exact (bisection to round-off) rather than interpolated.

    python build_scripts/gen_machine_data.py --grid fine -o build/data/srm_12_8_fine.txt
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
from scipy.interpolate import CubicSpline, PPoly

try:
    from srm_cosim.machine import data as machine_data
except ImportError:  # run from a checkout without installing the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python_harness"))
    from srm_cosim.machine import data as machine_data

CSV_COLUMNS = ("theta_deg", "i_A", "psi_Wb", "T_Nm")
DEFAULT_I_MAX = 30.0  # A, analytic source; a CSV source defaults to its own largest current
DEFAULT_NAME = "generic 12/8 SRM, analytic Torrey-type model (srm-cosim defaults)"


class InputError(Exception):
    """Bad input; the message names the file (and line) at fault and fits on one line."""


@dataclass(frozen=True)
class MachineParameters:
    """Machine geometry and analytic magnetisation parameters: the defaults of machine-model.md.

    This is the one place these defaults are defined; the CLI options are generated from it.
    """

    phases: int = field(default=3, metadata={"help": "number of phases m"})
    stator_poles: int = field(default=12, metadata={"help": "stator poles"})
    rotor_poles: int = field(default=8, metadata={"help": "rotor poles Nr (S = 180/Nr deg)"})
    Lq: float = field(default=0.023, metadata={"help": "unaligned inductance [H]"})
    Ld: float = field(default=0.30, metadata={"help": "aligned unsaturated inductance [H]"})
    Lsat: float = field(default=0.030, metadata={"help": "aligned saturated inductance [H]"})
    Im: float = field(default=15.0, metadata={"help": "current of a point on the aligned curve [A]"})
    psim: float = field(default=0.85, metadata={"help": "flux of that point [Wb]"})

    @property
    def half_pitch(self) -> float:
        """S [rad]."""
        return math.pi / self.rotor_poles

    @property
    def K1(self) -> float:
        """psi_m - Lsat*Im [Wb]."""
        return self.psim - self.Lsat * self.Im

    @property
    def K2(self) -> float:
        """(Ld - Lsat)/K1 [1/A]."""
        return (self.Ld - self.Lsat) / self.K1

    def check(self) -> None:
        """Raises InputError unless psi is strictly increasing in i (0 < Lq <= Lsat < Ld, K1 > 0)."""
        if min(self.phases, self.stator_poles, self.rotor_poles) < 1:
            raise InputError("phases, stator_poles and rotor_poles must be positive")
        if not (0.0 < self.Lq <= self.Lsat < self.Ld):
            raise InputError(
                f"analytic model needs 0 < Lq <= Lsat < Ld, got Lq={self.Lq:g}, Lsat={self.Lsat:g}, Ld={self.Ld:g}"
            )
        if self.K1 <= 0.0:
            raise InputError(f"analytic model needs psim > Lsat*Im, got K1 = {self.K1:g} Wb")


@dataclass(frozen=True)
class GridSpec:
    """Number of nodes on each (uniform) axis."""

    nx: int
    ni: int
    npsi: int
    nT: int


# Presets, measured against the analytic model with the default parameters and i_max = 30 A:
# largest bilinear-lookup error at the cell centres as a fraction of each table's value range
# (tests/test_machine_data.py::test_fine_grid_interpolation_error re-measures the fine grid).
#   fine   0.25 deg, 0.125 A, 5.4 mWb, 0.28 N.m; 2.3 MB:
#          psi_xi 2.6e-4, T_xi 1.2e-4, Wc_xi 5.5e-5, i_xpsi 5.6e-5, T_xpsi 2.6e-4, Wf_xpsi 7.8e-5
#   coarse 0.5 deg, 0.5 A, 21.7 mWb, 0.93 N.m; 0.30 MB:
#          psi_xi 3.7e-3, T_xi 5.1e-4, Wc_xi 3.2e-4, i_xpsi 2.4e-4, T_xpsi 1.0e-3, Wf_xpsi 2.5e-4
# psi_xT and i_xT are far rougher on either grid (0.2-0.5 % in the reachable cells away from
# x = 0 and S, beyond the first T cell; more there): i(x, T) grows like sqrt(T) near T = 0,
# steeply near x = 0 and S, and has a kink where the clamp at i_max starts.
# The error is set by the current/flux spacing (psi's knee at the aligned position); halving
# the x step as well (181 x 301 x 301 x 241) gives psi_xi 1.7e-4 but 5.7 MB, over budget.
GRID_PRESETS: dict[str, GridSpec] = {
    "fine": GridSpec(nx=91, ni=241, npsi=241, nT=201),  # plant default
    "coarse": GridSpec(nx=46, ni=61, npsi=61, nT=61),  # controller default, like a DSP table
}


class Magnetisation(Protocol):
    """psi, T and W' of a machine at fixed positions `x` (rad, one per table row).

    Each method takes currents of shape (len(x), m), row r belonging to x[r], and must be
    defined for every i >= 0 (extended beyond the data where needed); flux is strictly
    increasing in i and unbounded.
    """

    x: np.ndarray

    def flux(self, current: np.ndarray) -> np.ndarray: ...

    def torque(self, current: np.ndarray) -> np.ndarray: ...

    def coenergy(self, current: np.ndarray) -> np.ndarray: ...


class AnalyticMagnetisation:
    """The Torrey-type model of machine-model.md evaluated from its formulas."""

    def __init__(self, params: MachineParameters, x: np.ndarray) -> None:
        self.params = params
        self.x = np.asarray(x, dtype=float)
        u = (self.x / params.half_pitch)[:, None]  # x <= S: the tables cover 0..S only
        self._g = 3.0 * u**2 - 2.0 * u**3
        self._g_prime = (6.0 / params.half_pitch) * (u - u**2)

    def _saturation_flux(self, current: np.ndarray) -> np.ndarray:
        p = self.params
        return (p.Lsat - p.Lq) * current - p.K1 * np.expm1(-p.K2 * current)

    def _saturation_coenergy(self, current: np.ndarray) -> np.ndarray:
        p = self.params
        return 0.5 * (p.Lsat - p.Lq) * current**2 + p.K1 * (current + np.expm1(-p.K2 * current) / p.K2)

    def flux(self, current: np.ndarray) -> np.ndarray:
        return self.params.Lq * current + self._g * self._saturation_flux(current)

    def torque(self, current: np.ndarray) -> np.ndarray:
        return self._g_prime * self._saturation_coenergy(current)

    def coenergy(self, current: np.ndarray) -> np.ndarray:
        return 0.5 * self.params.Lq * current**2 + self._g * self._saturation_coenergy(current)


# ----------------------------------------------------------------------------------------------
# User grids from CSV


@dataclass(frozen=True)
class CsvGrid:
    """A full rectangular psi(theta, i), T(theta, i) grid read from a long-format CSV."""

    path: Path
    theta_deg: np.ndarray  # (n_theta,) increasing
    current: np.ndarray  # (n_i,) increasing, A
    flux: np.ndarray  # (n_theta, n_i), Wb
    torque: np.ndarray  # (n_theta, n_i), N.m
    line: np.ndarray  # (n_theta, n_i), CSV line of each point


def _csv_header(path: Path, line: int, fields: list[str]) -> list[int]:
    names = [f.strip().strip('"').strip() for f in fields]
    missing = [c for c in CSV_COLUMNS if c not in names]
    if missing:
        raise InputError(
            f"{path}:{line}: header with columns {','.join(CSV_COLUMNS)} expected, missing {','.join(missing)}"
        )
    return [names.index(c) for c in CSV_COLUMNS]


def _csv_value(path: Path, line: int, column: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{path}:{line}: a number expected in column {column}, found {text.strip()!r}") from None
    if not math.isfinite(value):
        raise InputError(f"{path}:{line}: a finite number expected in column {column}")
    return value


def read_csv_grid(path: Path) -> CsvGrid:
    """Reads the long-format CSV (any row order) and arranges it on its theta x i grid."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read: {exc}") from None
    columns: list[int] | None = None
    records: list[tuple[int, float, float, float, float]] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip():
            continue
        fields = next(csv.reader([raw]))
        if columns is None:
            columns = _csv_header(path, number, fields)
            continue
        if len(fields) <= max(columns):
            raise InputError(f"{path}:{number}: {max(columns) + 1} columns expected, found {len(fields)}")
        values = [_csv_value(path, number, name, fields[k]) for name, k in zip(CSV_COLUMNS, columns)]
        records.append((number, *values))
    if columns is None or not records:
        raise InputError(f"{path}: a header and data rows expected")
    return _arrange_grid(path, records)


def _arrange_grid(path: Path, records: list[tuple[int, float, float, float, float]]) -> CsvGrid:
    table = np.array([r[1:] for r in records])
    lines = np.array([r[0] for r in records])
    theta, theta_index = np.unique(table[:, 0], return_inverse=True)
    current, current_index = np.unique(table[:, 1], return_inverse=True)
    if len(theta) < 2 or len(current) < 2:
        raise InputError(f"{path}: at least 2 distinct theta_deg and 2 distinct i_A values expected")
    line = np.zeros((len(theta), len(current)), dtype=int)
    flux = np.empty(line.shape)
    torque = np.empty(line.shape)
    for k, (a, b) in enumerate(zip(theta_index, current_index)):
        if line[a, b]:
            raise InputError(
                f"{path}:{lines[k]}: duplicate point theta_deg={theta[a]:.12g}, "
                f"i_A={current[b]:.12g} (first on line {line[a, b]})"
            )
        line[a, b], flux[a, b], torque[a, b] = lines[k], table[k, 2], table[k, 3]
    if not line.all():
        a, b = np.argwhere(line == 0)[0]
        raise InputError(
            f"{path}: full rectangular grid expected ({len(theta)} theta x "
            f"{len(current)} i values), missing theta_deg={theta[a]:.12g}, "
            f"i_A={current[b]:.12g}"
        )
    return CsvGrid(path=path, theta_deg=theta, current=current, flux=flux, torque=torque, line=line)


def check_csv_grid(grid: CsvGrid) -> None:
    """Raises InputError naming the CSV row where psi does not increase with i, or psi(i=0) != 0."""
    if grid.current[0] != 0.0:
        raise InputError(f"{grid.path}: the data must start at i_A = 0, lowest current is {grid.current[0]:.12g}")
    steps = np.diff(grid.flux, axis=1)
    bad = np.argwhere(steps <= 0.0)
    if bad.size:
        a, b = bad[np.argmin(grid.line[bad[:, 0], bad[:, 1] + 1])]
        raise InputError(
            f"{grid.path}:{grid.line[a, b + 1]}: psi_Wb must increase with i_A "
            f"(theta_deg={grid.theta_deg[a]:.12g}: {grid.flux[a, b + 1]:.12g} Wb at "
            f"{grid.current[b + 1]:.12g} A <= {grid.flux[a, b]:.12g} Wb at "
            f"{grid.current[b]:.12g} A)"
        )
    remanence = np.abs(grid.flux[:, 0])
    if remanence.max() > 1e-6 * np.abs(grid.flux).max():
        a = int(np.argmax(remanence))
        raise InputError(f"{grid.path}:{grid.line[a, 0]}: psi_Wb = 0 expected at i_A = 0, found {grid.flux[a, 0]:.12g}")


def covering_rows(grid: CsvGrid, theta_offset_deg: float, half_pitch_deg: float) -> slice:
    """The theta rows whose x = theta - offset cover [0, S] with one node at or beyond each end."""
    x = grid.theta_deg - theta_offset_deg
    tolerance = 1e-9 * half_pitch_deg
    at_or_below = np.nonzero(x <= tolerance)[0]
    at_or_above = np.nonzero(x >= half_pitch_deg - tolerance)[0]
    if not at_or_below.size or not at_or_above.size:
        raise InputError(
            f"{grid.path}: data covers x = theta_deg - {theta_offset_deg:g} = "
            f"{x[0]:.6g}..{x[-1]:.6g} deg, which must include [0, S] = "
            f"[0, {half_pitch_deg:.6g}] deg (0 = unaligned); check --theta-offset-deg"
        )
    return slice(int(at_or_below[-1]), int(at_or_above[0]) + 1)


class _RowPolynomials:
    """A scipy PPoly in i per table row (rows on the trailing axis), evaluated row by row."""

    def __init__(self, poly: PPoly) -> None:
        self.breaks = poly.x
        self.coefficients = poly.c  # (order, intervals, rows)

    def __call__(self, current: np.ndarray) -> np.ndarray:
        interval = np.clip(np.searchsorted(self.breaks, current, side="right") - 1, 0, len(self.breaks) - 2)
        offset = current - self.breaks[interval]
        rows = np.arange(current.shape[0])[:, None]
        value = self.coefficients[0, interval, rows]
        for order in range(1, self.coefficients.shape[0]):
            value = value * offset + self.coefficients[order, interval, rows]
        return value


def _spline(nodes: np.ndarray, values: np.ndarray, axis: int) -> CubicSpline:
    """Cubic not-a-knot spline; with 2 or 3 nodes scipy falls back to a line or a parabola."""
    return CubicSpline(nodes, values, axis=axis, bc_type="not-a-knot")


class SplineMagnetisation:
    """psi and T of a CSV grid, resampled by cubic splines (first along x, then along i).

    W' is the exact integral of the flux spline. Beyond the largest data current i_m psi is
    extended linearly with its end slope s(x); T and W' are extended consistently with it
    (W' = W'_m + psi_m*d + s*d^2/2, T = dW'/dx = T_m + psi_m'*d + s'*d^2/2, d = i - i_m), so
    T_xpsi and W_f_xpsi keep T = -dW_f/dx there too.
    """

    def __init__(self, grid: CsvGrid, rows: slice, theta_offset_deg: float, x: np.ndarray) -> None:
        self.x = np.asarray(x, dtype=float)
        data_x = np.radians(grid.theta_deg[rows] - theta_offset_deg)
        current = grid.current
        along_x_flux = _spline(data_x, grid.flux[rows], axis=0)
        flux_columns = along_x_flux(self.x)  # (nx, n_i)
        flux_x_columns = along_x_flux.derivative()(self.x)  # d psi/dx at the data currents
        torque_columns = _spline(data_x, grid.torque[rows], axis=0)(self.x)
        flux_rows = _spline(current, flux_columns.T, axis=0)
        flux_x_rows = _spline(current, flux_x_columns.T, axis=0)
        self._flux = _RowPolynomials(flux_rows)
        self._coenergy = _RowPolynomials(flux_rows.antiderivative())
        self._torque = _RowPolynomials(_spline(current, torque_columns.T, axis=0))
        self.current_end = float(current[-1])
        end = np.full((len(self.x), 1), self.current_end)
        self._end_flux = flux_columns[:, -1:]
        self._end_slope = _RowPolynomials(flux_rows.derivative())(end)
        self._end_coenergy = self._coenergy(end)
        self._end_torque = torque_columns[:, -1:]
        self._end_flux_x = flux_x_columns[:, -1:]
        self._end_slope_x = _RowPolynomials(flux_x_rows.derivative())(end)
        if np.any(self._end_slope <= 0.0):
            raise InputError(
                f"{grid.path}: psi_Wb must increase with i_A at the largest current "
                f"({self.current_end:.12g} A) after resampling"
            )

    def _extend(
        self,
        current: np.ndarray,
        inside: Callable[[np.ndarray], np.ndarray],
        outside: Callable[[np.ndarray], np.ndarray],
    ) -> np.ndarray:
        beyond = np.maximum(current - self.current_end, 0.0)
        return np.where(current <= self.current_end, inside(np.minimum(current, self.current_end)), outside(beyond))

    def flux(self, current: np.ndarray) -> np.ndarray:
        return self._extend(current, self._flux, lambda d: self._end_flux + self._end_slope * d)

    def torque(self, current: np.ndarray) -> np.ndarray:
        return self._extend(
            current, self._torque, lambda d: self._end_torque + self._end_flux_x * d + 0.5 * self._end_slope_x * d**2
        )

    def coenergy(self, current: np.ndarray) -> np.ndarray:
        return self._extend(
            current, self._coenergy, lambda d: self._end_coenergy + self._end_flux * d + 0.5 * self._end_slope * d**2
        )


# ----------------------------------------------------------------------------------------------
# Tables


def bisect_increasing(
    function: Callable[[np.ndarray], np.ndarray], target: np.ndarray, low: np.ndarray, high: np.ndarray
) -> np.ndarray:
    """Solves function(i) = target elementwise for an increasing function, to round-off.

    Parameters:
        function: elementwise increasing on [low, high], arrays of target's shape in and out
        target, low, high: broadcastable arrays with function(low) <= target <= function(high)
    Returns:
        the root, an array of target's shape
    """
    low, high = (np.broadcast_to(np.asarray(a, float), target.shape).copy() for a in (low, high))
    for _ in range(2200):  # ~60 for a bracket [0, b], 2200 exhausts any double bracket
        middle = low + 0.5 * (high - low)
        below = function(middle) < target
        converged = (middle == low) | (middle == high)
        low = np.where(below, middle, low)
        high = np.where(below, high, middle)
        if converged.all():
            break
    return low + 0.5 * (high - low)


def invert_flux(model: Magnetisation, flux: np.ndarray, current_start: float) -> np.ndarray:
    """i(x, psi) for psi of shape (nx, n); brackets grow beyond the table where needed."""
    high = np.full(flux.shape, current_start)
    for _ in range(64):
        short = model.flux(high) < flux
        if not short.any():
            break
        high = np.where(short, 2.0 * high, high)
    # psi = 0 means i = 0; an empty bracket also spares bisecting down to subnormal numbers
    return bisect_increasing(model.flux, flux, 0.0, np.where(flux > 0.0, high, 0.0))


def invert_torque(model: Magnetisation, torque: np.ndarray, current_max: float) -> np.ndarray:
    """i(x, T) for T of shape (nx, n) on [0, current_max]; i_max where T is out of reach, 0 at T = 0."""
    reach = model.torque(np.full((torque.shape[0], 1), current_max))
    reachable = (torque <= reach) & (reach > 0.0) & (torque > 0.0)
    current = bisect_increasing(
        model.torque, np.where(reachable, torque, 0.0), 0.0, np.where(reachable, current_max, 0.0)
    )
    current = np.where(reachable, current, current_max)
    return np.where(torque > 0.0, current, 0.0)


def build_tables(
    model: Magnetisation, current_axis: np.ndarray, grid: GridSpec, torque_max: float | None
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """All eight tables of the format from one magnetisation model.

    Returns:
        (axes, tables) keyed as machine_data.AXIS_UNITS / machine_data.TABLES, x in rad
    """
    rows = len(model.x)
    current = np.broadcast_to(current_axis, (rows, len(current_axis)))
    tables = {"psi_xi": model.flux(current), "T_xi": model.torque(current), "Wc_xi": model.coenergy(current)}
    flux_axis = np.linspace(0.0, tables["psi_xi"][-1, -1], grid.npsi)
    flux = np.broadcast_to(flux_axis, (rows, grid.npsi))
    current_of_flux = invert_flux(model, flux, current_axis[-1])
    tables["i_xpsi"] = current_of_flux
    tables["T_xpsi"] = model.torque(current_of_flux)
    tables["Wf_xpsi"] = flux * current_of_flux - model.coenergy(current_of_flux)
    torque_end = float(tables["T_xi"].max()) if torque_max is None else torque_max
    if not torque_end > 0.0:
        raise InputError(f"the torque axis needs T-max > 0, got {torque_end:g}")
    torque_axis = np.linspace(0.0, torque_end, grid.nT)
    current_of_torque = invert_torque(model, np.broadcast_to(torque_axis, (rows, grid.nT)), float(current_axis[-1]))
    tables["i_xT"] = current_of_torque
    tables["psi_xT"] = model.flux(current_of_torque)
    axes = {"x": model.x, "i": current_axis, "psi": flux_axis, "T": torque_axis}
    return axes, tables


def position_axis(params: MachineParameters, nx: int) -> np.ndarray:
    """Uniform x axis 0..S [rad], built in degrees as the file stores it."""
    return np.radians(np.linspace(0.0, 180.0 / params.rotor_poles, nx))


def check_flux_rows(path: str, tables: dict[str, np.ndarray]) -> None:
    """Resampled data must keep psi strictly increasing in i (a spline can overshoot)."""
    for name in machine_data.INCREASING_TABLES:
        bad = np.argwhere(np.diff(tables[name], axis=1) <= 0.0)
        if bad.size:
            raise InputError(
                f"{path}: {name} not strictly increasing after resampling "
                f"(row {bad[0][0] + 1}); try a coarser output grid or smoother data"
            )


# ----------------------------------------------------------------------------------------------
# Command line


def parameter_comments(params: MachineParameters) -> list[str]:
    return [
        f"analytic Torrey-type model of machine-model.md: Lq = {params.Lq:.12g} H, "
        f"Ld = {params.Ld:.12g} H, Lsat = {params.Lsat:.12g} H, Im = {params.Im:.12g} A, "
        f"psim = {params.psim:.12g} Wb (K1 = {params.K1:.12g} Wb, K2 = {params.K2:.12g} 1/A)"
    ]


def grid_comment(axes: dict[str, np.ndarray]) -> str:
    return "uniform grid: " + ", ".join(
        f"{n} {len(v)} nodes 0..{(np.degrees(v[-1]) if n == 'x' else v[-1]):.6g} {machine_data.AXIS_UNITS[n]}"
        for n, v in axes.items()
    )


def write_analytic_csv(
    path: Path, params: MachineParameters, x: np.ndarray, current_axis: np.ndarray, theta_offset_deg: float
) -> None:
    """Long-format CSV of the analytic psi and T on the x, i grid (theta = x + offset)."""
    model = AnalyticMagnetisation(params, x)
    current = np.broadcast_to(current_axis, (len(x), len(current_axis)))
    flux, torque = model.flux(current), model.torque(current)
    lines = [",".join(CSV_COLUMNS)]
    for r, position in enumerate(np.degrees(x) + theta_offset_deg):
        lines += [
            f"{position:.12g},{current_axis[c]:.12g},{flux[r, c]:.12g},{torque[r, c]:.12g}"
            for c in range(len(current_axis))
        ]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def parse_arguments(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument("-o", "--output", type=Path, help="machine-data file to write")
    parser.add_argument(
        "--grid", choices=sorted(GRID_PRESETS), default="fine", help="grid preset (fine: plant, coarse: controller)"
    )
    for axis in ("nx", "ni", "npsi", "nT"):
        parser.add_argument(f"--{axis}", type=int, help=f"override the preset's {axis}")
    parser.add_argument(
        "--i-max",
        type=float,
        help=f"largest tabulated current [A] (analytic: {DEFAULT_I_MAX:g}; CSV: the data's largest current)",
    )
    parser.add_argument("--T-max", dest="T_max", type=float, help="end of the torque axis [N.m] (default: max of T_xi)")
    parser.add_argument("--name", help="machine name for the header")
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--from-csv",
        type=Path,
        help="user grid: CSV with columns " + ",".join(CSV_COLUMNS) + " on a full theta x i grid",
    )
    source.add_argument("--to-csv", type=Path, help="also write the analytic psi, T on the x, i grid as such a CSV")
    parser.add_argument(
        "--theta-offset-deg",
        type=float,
        default=0.0,
        help="x = theta - offset (x = 0 unaligned); --to-csv writes theta = x + offset",
    )
    for f in dataclasses.fields(MachineParameters):
        parser.add_argument(
            f"--{f.name.replace('_', '-')}",
            dest=f.name,
            type=type(f.default),
            default=f.default,
            help=f.metadata["help"],
        )
    arguments = parser.parse_args(argv)
    if arguments.output is None and arguments.to_csv is None:
        parser.error("nothing to write: give -o/--output and/or --to-csv")
    return arguments


def grid_from_arguments(arguments: argparse.Namespace) -> GridSpec:
    preset = GRID_PRESETS[arguments.grid]
    overrides = {k: getattr(arguments, k) for k in ("nx", "ni", "npsi", "nT") if getattr(arguments, k) is not None}
    grid = dataclasses.replace(preset, **overrides)
    if min(dataclasses.astuple(grid)) < 2:
        raise InputError(f"every axis needs at least 2 nodes, got {grid}")
    return grid


def generate(arguments: argparse.Namespace) -> None:
    params = MachineParameters(**{f.name: getattr(arguments, f.name) for f in dataclasses.fields(MachineParameters)})
    grid = grid_from_arguments(arguments)
    x = position_axis(params, grid.nx)
    if arguments.from_csv is not None:
        csv_grid = read_csv_grid(arguments.from_csv)
        check_csv_grid(csv_grid)
        rows = covering_rows(csv_grid, arguments.theta_offset_deg, 180.0 / params.rotor_poles)
        current_max = float(csv_grid.current[-1]) if arguments.i_max is None else arguments.i_max
        if not 0.0 < current_max <= csv_grid.current[-1]:
            raise InputError(
                f"{arguments.from_csv}: data covers i_A up to "
                f"{csv_grid.current[-1]:.12g} A, --i-max {current_max:g} is outside"
            )
        model: Magnetisation = SplineMagnetisation(csv_grid, rows, arguments.theta_offset_deg, x)
        name = arguments.name or (
            f"{params.stator_poles}/{params.rotor_poles} SRM, user data {arguments.from_csv.name}"
        )
        source = f"user:{arguments.from_csv.name}"
        comments = [
            f"resampled from {arguments.from_csv.name}: {len(csv_grid.theta_deg)} theta x "
            f"{len(csv_grid.current)} i values, x = theta_deg - "
            f"{arguments.theta_offset_deg:.12g} deg; cubic splines in x then i, W' = exact "
            "integral of the psi spline, linear psi extension beyond the data"
        ]
    else:
        params.check()
        current_max = DEFAULT_I_MAX if arguments.i_max is None else arguments.i_max
        if not current_max > 0.0:
            raise InputError(f"--i-max must be > 0, got {current_max:g}")
        model = AnalyticMagnetisation(params, x)
        name = arguments.name or (
            DEFAULT_NAME
            if params == MachineParameters()
            else f"{params.stator_poles}/{params.rotor_poles} SRM, analytic Torrey-type model (custom parameters)"
        )
        source = "analytic Torrey-type model, machine-model.md"
        comments = parameter_comments(params)
    current_axis = np.linspace(0.0, current_max, grid.ni)
    if arguments.to_csv is not None:
        write_analytic_csv(arguments.to_csv, params, x, current_axis, arguments.theta_offset_deg)
    if arguments.output is None:
        return
    axes, tables = build_tables(model, current_axis, grid, arguments.T_max)
    check_flux_rows(str(arguments.from_csv or arguments.output), tables)
    md = machine_data.make_machine_data(
        name=name,
        phases=params.phases,
        stator_poles=params.stator_poles,
        rotor_poles=params.rotor_poles,
        source=source,
        axes=axes,
        tables=tables,
    )
    comments = [
        "written by build_scripts/gen_machine_data.py; format: docs/machine-data-format.md",
        *comments,
        grid_comment(axes),
        "psi_xT, i_xT: clamped at i_max where T is out of reach; i = 0 at T = 0",
    ]
    arguments.output.parent.mkdir(parents=True, exist_ok=True)
    machine_data.write(arguments.output, md, comments)


def main(argv: Sequence[str] | None = None) -> int:
    arguments = parse_arguments(argv)
    try:
        generate(arguments)
    except InputError as exc:
        print(f"gen_machine_data: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"gen_machine_data: error: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
