#!/usr/bin/env python3
"""Machine data of a 12/8 SRM from its geometry: 2D nonlinear finite elements (NGSolve).

    python build_scripts/gen_machine_fea.py python_harness/srm_cosim/machine/fea/fea_12_8.toml

reads the geometry and steel of GEOMETRY.toml, solves the magnetostatic field of phase 1 on the
TOML's [sweep] grid of rotor positions 0..S (unaligned..aligned; the other half follows from the
symmetry psi(2S-x) = psi(x)) and currents, and writes, next to the TOML unless told otherwise:
  <stem>_fe.csv        the FE results per (x, i): psi, the co-energy torque, the Maxwell-stress
                       torque and the field co-energy (columns theta_deg,i_A,psi_Wb,T_Nm,... that
                       gen_machine_data.py --from-csv reads too)
  <stem>.txt           the plant's machine-data file (fine grid, docs/machine-data-format.md)
  <stem>_coarse.txt    the controller's (coarse grid, like a DSP table)
`--from-fe-csv` rebuilds the two machine-data files from an existing FE CSV without the FE library.

The tables come from one magnetisation model: psi(x, i) is a cubic spline in x with dpsi/dx = 0
at x = 0 and S (the symmetry), then a cubic spline in i; W' is its exact integral in i and the
torque T = dW'/dx = int_0^i dpsi/dx di' (co-energy method), so psi, T and the energies are
consistent as the format requires. The Maxwell-stress torque is the independent check, reported.
Needs the `fea` extra (pip install -e '.[fea]'); the committed outputs mean nothing else does.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gen_machine_data as gmd  # noqa: E402
from fea_model import GeometryFileError, load_geometry  # noqa: E402

GENERATOR_VERSION = "1"
FE_COLUMNS = ("theta_deg", "i_A", "psi_Wb", "T_Nm", "T_mst_Nm", "Wc_field_J", "newton_steps")


def file_hash(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def source_hash(name: str) -> str:
    """Content hash of one of this folder's scripts (recorded in every file written)."""
    return file_hash(Path(__file__).resolve().parent / name)


def sweep_axes(raw: dict) -> tuple[np.ndarray, np.ndarray]:
    """Positions [deg] 0..S and currents [A] of the TOML's [sweep]."""
    sweep = raw.get("sweep")
    if not isinstance(sweep, dict):
        raise GeometryFileError("section [sweep] missing")
    half = 180.0 / raw["machine"]["rotor_poles"]
    step = float(sweep.get("x_step_deg", 0))
    n = round(half / step) if step > 0 else 0
    if n < 2 or abs(n * step - half) > 1e-9:
        raise GeometryFileError(f"[sweep] x_step_deg must divide S = {half:g} deg into at least 2 steps")
    currents = np.asarray(sweep.get("currents_A", []), dtype=float)
    if currents.ndim != 1 or len(currents) < 4 or currents[0] != 0.0 or np.any(np.diff(currents) <= 0):
        raise GeometryFileError("[sweep] currents_A: at least 4 increasing values from 0 expected")
    return np.linspace(0.0, half, n + 1), currents


# ----------------------------------------------------------------------------------------------
# The magnetisation model of the tables


class FeaMagnetisation:
    """psi, T, W' from an FE grid psi[x_k, i_j] (x_k from 0 to S, i_j from 0).

    Along x: a cubic spline with zero slope at both ends (psi is even about 0 and S); along i: a
    not-a-knot cubic spline. T = int_0^i dpsi/dx di' (exactly dW'/dx of the same splines).
    Beyond the last FE current psi continues linearly with its end slope (as gen_machine_data's
    CSV source does), T and W' consistently with it.
    """

    def __init__(self, x_deg: np.ndarray, current: np.ndarray, flux: np.ndarray, x: np.ndarray) -> None:
        self.x = np.asarray(x, dtype=float)
        along_x = CubicSpline(np.radians(x_deg), flux, axis=0, bc_type="clamped")
        columns = along_x(self.x)  # (nx, n_i)
        columns_x = along_x.derivative()(self.x)
        flux_rows = CubicSpline(current, columns.T, axis=0, bc_type="not-a-knot")
        flux_x_rows = CubicSpline(current, columns_x.T, axis=0, bc_type="not-a-knot")
        self._flux = gmd._RowPolynomials(flux_rows)
        self._coenergy = gmd._RowPolynomials(flux_rows.antiderivative())
        self._torque = gmd._RowPolynomials(flux_x_rows.antiderivative())
        self.current_end = float(current[-1])
        end = np.full((len(self.x), 1), self.current_end)
        self._end = {
            "flux": self._flux(end),
            "slope": gmd._RowPolynomials(flux_rows.derivative())(end),
            "coenergy": self._coenergy(end),
            "torque": self._torque(end),
            "flux_x": gmd._RowPolynomials(flux_x_rows)(end),
            "slope_x": gmd._RowPolynomials(flux_x_rows.derivative())(end),
        }
        if np.any(self._end["slope"] <= 0.0):
            row = int(np.argmax(self._end["slope"][:, 0] <= 0.0))
            raise gmd.InputError(
                f"psi must increase with i at the largest FE current ({self.current_end:g} A), but its spline "
                f"falls at x = {np.degrees(self.x[row]):.6g} deg: the FE currents are too sparse there"
            )

    def _split(self, current: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        inside = current <= self.current_end
        return inside, np.minimum(current, self.current_end), np.maximum(current - self.current_end, 0.0)

    def flux(self, current: np.ndarray) -> np.ndarray:
        inside, c, d = self._split(current)
        return np.where(inside, self._flux(c), self._end["flux"] + self._end["slope"] * d)

    def coenergy(self, current: np.ndarray) -> np.ndarray:
        inside, c, d = self._split(current)
        e = self._end
        return np.where(inside, self._coenergy(c), e["coenergy"] + e["flux"] * d + 0.5 * e["slope"] * d**2)

    def torque(self, current: np.ndarray) -> np.ndarray:
        inside, c, d = self._split(current)
        e = self._end
        return np.where(inside, self._torque(c), e["torque"] + e["flux_x"] * d + 0.5 * e["slope_x"] * d**2)


def coenergy_torque(x_deg: np.ndarray, current: np.ndarray, flux: np.ndarray) -> np.ndarray:
    """The co-energy torque dW'/dx on the FE nodes themselves, from the splines of FeaMagnetisation."""
    model = FeaMagnetisation(x_deg, current, flux, np.radians(x_deg))
    return model.torque(np.broadcast_to(current, flux.shape).copy())


# ----------------------------------------------------------------------------------------------
# FE sweep and its CSV


def run_fe(geometry_path: Path, progress: bool = True, mesh_factor: float = 1.0) -> dict[str, np.ndarray]:
    """Every FE solve of the sweep; arrays [x, i] of psi, W'_field, T_mst, Newton steps."""
    from tqdm import tqdm

    g, raw = load_geometry(geometry_path)
    if mesh_factor != 1.0:
        g = g.scaled_mesh(mesh_factor)
    x_deg, current = sweep_axes(raw)
    shape = (len(x_deg), len(current))
    out = {k: np.zeros(shape) for k in ("psi", "Wc_field", "T_mst", "steps")}
    with tqdm(total=len(x_deg) * len(current), desc="FE solves", unit="solve", disable=not progress) as bar:
        for k, x in enumerate(x_deg):
            from fea_model import Problem

            problem = Problem(g, float(x))
            for j, i in enumerate(current):
                s = problem.solve(float(i))
                out["psi"][k, j], out["Wc_field"][k, j] = s.psi, s.coenergy
                out["T_mst"][k, j], out["steps"][k, j] = s.torque_mst, s.newton_steps
                bar.update()
    out["x_deg"], out["current"] = x_deg, current
    out["T"] = coenergy_torque(x_deg, current, out["psi"])
    return out


def write_fe_csv(path: Path, fe: dict[str, np.ndarray]) -> None:
    with path.open("w", newline="", encoding="ascii") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(FE_COLUMNS)
        for k, x in enumerate(fe["x_deg"]):
            for j, i in enumerate(fe["current"]):
                w.writerow(
                    [
                        "%.12g" % x,
                        "%.12g" % i,
                        "%.12g" % fe["psi"][k, j],
                        "%.12g" % fe["T"][k, j],
                        "%.12g" % fe["T_mst"][k, j],
                        "%.12g" % fe["Wc_field"][k, j],
                        "%d" % fe["steps"][k, j],
                    ]
                )


def read_fe_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open(encoding="ascii") as f:
        rows = list(csv.DictReader(f))
    if not rows or any(c not in rows[0] for c in FE_COLUMNS):
        raise gmd.InputError(f"{path}: an FE CSV with columns {','.join(FE_COLUMNS)} expected")
    x_deg = np.unique([float(r["theta_deg"]) for r in rows])
    current = np.unique([float(r["i_A"]) for r in rows])
    if len(rows) != len(x_deg) * len(current):
        raise gmd.InputError(f"{path}: a full grid of {len(x_deg)} x {len(current)} points expected, got {len(rows)}")
    out: dict[str, np.ndarray] = {"x_deg": x_deg, "current": current}
    for key, column in (
        ("psi", "psi_Wb"),
        ("T", "T_Nm"),
        ("T_mst", "T_mst_Nm"),
        ("Wc_field", "Wc_field_J"),
        ("steps", "newton_steps"),
    ):
        grid = np.zeros((len(x_deg), len(current)))
        for r in rows:
            grid[np.searchsorted(x_deg, float(r["theta_deg"])), np.searchsorted(current, float(r["i_A"]))] = float(
                r[column]
            )
        out[key] = grid
    return out


def torque_agreement(fe: dict[str, np.ndarray]) -> dict[str, float]:
    """Co-energy torque vs Maxwell-stress torque over the grid, as a fraction of the peak torque."""
    T, T_mst = fe["T"], fe["T_mst"]
    peak = float(np.abs(T).max())
    rated = int(np.argmin(np.abs(fe["current"] - 5.0)))
    wc_integral = np.array([CubicSpline(fe["current"], row).antiderivative()(fe["current"]) for row in fe["psi"]])
    return {
        "peak_T": peak,
        "max_dev_over_peak": float(np.abs(T - T_mst).max() / peak),
        "rated_max_dev_over_peak_rated": float(np.abs(T[:, rated] - T_mst[:, rated]).max() / np.abs(T[:, rated]).max()),
        "coenergy_field_vs_integral": float(np.abs(wc_integral - fe["Wc_field"]).max() / np.abs(fe["Wc_field"]).max()),
    }


# ----------------------------------------------------------------------------------------------
# Machine-data files


def write_machine_file(
    out: Path, fe: dict[str, np.ndarray], geometry_path: Path, raw: dict, preset: str, fe_csv: Path
) -> None:
    grid = gmd.GRID_PRESETS[preset]
    m = raw["machine"]
    half = 180.0 / m["rotor_poles"]
    x = np.radians(np.linspace(0.0, half, grid.nx))
    model = FeaMagnetisation(fe["x_deg"], fe["current"], fe["psi"], x)
    current_axis = np.linspace(0.0, float(fe["current"][-1]), grid.ni)
    axes, tables = gmd.build_tables(model, current_axis, grid, None)
    gmd.check_flux_rows(str(out), tables)
    agreement = torque_agreement(fe)
    md = gmd.machine_data.make_machine_data(
        name=m["name"] + ("" if preset == "fine" else ", coarse grid"),
        phases=m["phases"],
        stator_poles=m["stator_poles"],
        rotor_poles=m["rotor_poles"],
        source=f"2D nonlinear FEA (NGSolve) of {geometry_path.name}, gen_machine_fea.py v{GENERATOR_VERSION}",
        axes=axes,
        tables=tables,
    )
    comments = [
        "written by build_scripts/gen_machine_fea.py; format: docs/machine-data-format.md; see docs/machine-fea.md",
        f"generator version {GENERATOR_VERSION}; sha256: gen_machine_fea.py {source_hash('gen_machine_fea.py')}, "
        f"fea_model.py {source_hash('fea_model.py')}",
        f"geometry {geometry_path.name} sha256 {file_hash(geometry_path)}; "
        f"FE results {fe_csv.name} sha256 {file_hash(fe_csv)}",
        f"FE grid: {len(fe['x_deg'])} positions 0..{half:g} deg x {len(fe['current'])} currents "
        f"0..{fe['current'][-1]:g} A; 2D, end winding and axial fringing ignored",
        f"material: {raw['material']['name']} ({raw['material']['source']})",
        "T = dW'/dx of the psi splines (co-energy); Maxwell-stress torque on the FE nodes agrees to "
        f"{100 * agreement['max_dev_over_peak']:.2f} % of the peak {agreement['peak_T']:.3f} N.m",
        "psi continued linearly beyond the largest FE current",
        gmd.grid_comment(axes),
        "psi_xT, i_xT: clamped at i_max where T is out of reach; i = 0 at T = 0",
    ]
    gmd.machine_data.write(out, md, comments)


def parse_arguments(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("geometry", type=Path, help="geometry TOML (e.g. srm_cosim/machine/fea/fea_12_8.toml)")
    p.add_argument("-o", "--output", type=Path, help="plant machine-data file (default: <geometry stem>.txt)")
    p.add_argument("--from-fe-csv", type=Path, help="skip the FE solves: rebuild the tables from this FE CSV")
    p.add_argument("--mesh-factor", type=float, default=1.0, help="scale every mesh size of the TOML")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_arguments(argv)
    geometry: Path = args.geometry
    try:
        _, raw = load_geometry(geometry)
        sweep_axes(raw)
        out = args.output or geometry.with_suffix(".txt")
        fe_csv = out.with_name(out.stem + "_fe.csv")
        if args.from_fe_csv is not None:
            fe = read_fe_csv(args.from_fe_csv)
            fe_csv = args.from_fe_csv
        else:
            fe = run_fe(geometry, progress=not args.quiet, mesh_factor=args.mesh_factor)
            write_fe_csv(fe_csv, fe)
        write_machine_file(out, fe, geometry, raw, "fine", fe_csv)
        write_machine_file(out.with_name(out.stem + "_coarse.txt"), fe, geometry, raw, "coarse", fe_csv)
    except (GeometryFileError, gmd.InputError) as exc:
        print(f"gen_machine_fea: error: {exc}", file=sys.stderr)
        return 1
    agreement = torque_agreement(fe)
    written = [out, out.with_name(out.stem + "_coarse.txt")] + ([] if args.from_fe_csv else [fe_csv])
    print(
        f"wrote {', '.join(map(str, written))}; torque co-energy vs Maxwell stress: "
        f"max {100 * agreement['max_dev_over_peak']:.2f} % of peak {agreement['peak_T']:.3f} N.m; "
        f"field W' vs int psi di: {100 * agreement['coenergy_field_vs_integral']:.3f} %"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
