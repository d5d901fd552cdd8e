"""Tests of the machine-data generator, the file format's one validator (the C loader, through
SRMPlant's `machine_data` parameter), the structural Python reader and the reference plant solver.

Every tolerance is derived from the grid spacing and a derivative bound of the analytic model
of machine-model.md, implemented again here (independently of the generator) with the spec's
default parameters.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import reference_plant
from md_corruptions import corruption_cases
from srm_cosim.fmi.fmu import FmuCallError
from srm_cosim.machine import data as machine_data
from srm_cosim.machine.data import MachineDataError, fold_position, lookup
from srm_cosim.machine.speed import rpm_to_rad_per_s

ROOT = Path(__file__).resolve().parents[1]
GENERATOR = ROOT / "build_scripts" / "gen_machine_data.py"

# ---- the spec's model (machine-model.md), defaults as printed there --------------------------
LQ, LD, LSAT, IM, PSIM = 0.023, 0.30, 0.030, 15.0, 0.85
K1 = PSIM - LSAT * IM
K2 = (LD - LSAT) / K1
S = math.pi / 8  # half pitch of the 12/8 machine [rad]
I_MAX = 30.0  # generator default [A]
U_DC, R_PHASE = 300.0, 0.9


def g(x):
    u = np.asarray(x) / S
    return 3 * u**2 - 2 * u**3


def g_prime(x):
    u = np.asarray(x) / S
    return 6 / S * (u - u**2)


G3 = -12 / S**3  # g''' is constant on 0..S: g is a cubic


def sat_flux(i):  # (Lsat - Lq) i + K1 (1 - e^(-K2 i))
    return (LSAT - LQ) * i + K1 * (1 - np.exp(-K2 * i))


def sat_coenergy(i):  # 1/2 (Lsat - Lq) i^2 + K1 (i - (1 - e^(-K2 i))/K2)
    return 0.5 * (LSAT - LQ) * i**2 + K1 * (i - (1 - np.exp(-K2 * i)) / K2)


def flux(x, i):
    return LQ * i + g(x) * sat_flux(i)


def torque(x, i):
    return g_prime(x) * sat_coenergy(i)


def coenergy(x, i):
    return 0.5 * LQ * i**2 + g(x) * sat_coenergy(i)


def dflux_di(x, i):
    return LQ + g(x) * ((LSAT - LQ) + K1 * K2 * np.exp(-K2 * i))


def d2flux_di2(x, i):
    return -g(x) * K1 * K2**2 * np.exp(-K2 * i)


def current_from_flux(x, psi):
    """Newton from i = 0; psi is concave and increasing in i, so the iterates rise monotonically."""
    i = np.zeros(np.broadcast(x, psi).shape)
    for _ in range(100):
        i = i - (flux(x, i) - psi) / dflux_di(x, i)
    return i


# ---- generated files ------------------------------------------------------------------------


def run_generator(*args: str | Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(GENERATOR), *map(str, args)], capture_output=True, text=True, cwd=ROOT)


def generate(*args: str | Path) -> None:
    result = run_generator(*args)
    assert result.returncode == 0, result.stderr


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("machine_data")


@pytest.fixture(scope="session")
def fine_path(data_dir) -> Path:
    path = data_dir / "srm_12_8_fine.txt"
    generate("--grid", "fine", "-o", path)
    return path


@pytest.fixture(scope="session")
def coarse_path(data_dir) -> Path:
    path = data_dir / "srm_12_8_coarse.txt"
    generate("--grid", "coarse", "-o", path)
    return path


@pytest.fixture(scope="session")
def fine(fine_path) -> machine_data.MachineData:
    return machine_data.load(fine_path)


@pytest.fixture(scope="session")
def coarse(coarse_path) -> machine_data.MachineData:
    return machine_data.load(coarse_path)


def shuffled_csv(source: Path, target: Path, seed: int = 1) -> None:
    header, *rows = source.read_text().splitlines()
    order = np.random.default_rng(seed).permutation(len(rows))
    target.write_text("\n".join([header, *(rows[k] for k in order)]) + "\n")


@pytest.fixture(scope="session")
def round_trip(data_dir) -> machine_data.MachineData:
    """Analytic fine grid -> CSV with an FEA-like angle origin (aligned at 67.5 deg), shuffled
    rows -> back through --from-csv onto the same grid."""
    exported, shuffled = data_dir / "analytic_export.csv", data_dir / "analytic_shuffled.csv"
    generate("--grid", "fine", "--theta-offset-deg", "45", "--to-csv", exported)
    shuffled_csv(exported, shuffled)
    path = data_dir / "round_trip.txt"
    generate("--grid", "fine", "--from-csv", shuffled, "--theta-offset-deg", "45", "-o", path)
    return machine_data.load(path)


@pytest.fixture(scope="session")
def resampled(data_dir) -> machine_data.MachineData:
    """A coarse CSV grid (0.5 deg, 0.5 A) resampled onto the fine output grid."""
    exported = data_dir / "analytic_coarse.csv"
    generate("--grid", "coarse", "--to-csv", exported)
    path = data_dir / "resampled.txt"
    generate("--grid", "fine", "--from-csv", exported, "-o", path)
    return machine_data.load(path)


def trapezoid(values: np.ndarray, t: np.ndarray) -> float:
    """Trapezoidal integral (np.trapz is gone from numpy 2, np.trapezoid new in it)."""
    return float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(t)))


def spacing(axis: np.ndarray) -> float:
    steps = np.diff(axis)
    assert np.allclose(steps, steps[0], rtol=1e-9), "generator axes are uniform"
    return float(steps[0])


# ---- 1. check values -----------------------------------------------------------------------


def test_spec_check_values_from_the_fine_table(fine):
    # S, S/2 and 5 A, 10 A are grid nodes, so lookups return the formula to %.12g precision.
    checks = [
        ("psi_xi", S, 5.0, flux(S, 5.0), 0.536, 0.0005),
        ("psi_xi", 0.0, 5.0, flux(0.0, 5.0), 0.115, 0.0005),
        ("T_xi", S / 2, 5.0, torque(S / 2, 5.0), 5.79, 0.005),
        ("T_xi", S / 2, 10.0, torque(S / 2, 10.0), 14.35, 0.005),
    ]
    for table, x, i, exact, rounded, half_digit in checks:
        value = lookup(fine, table, x, i)
        assert value == pytest.approx(exact, rel=1e-11), table
        assert abs(value - rounded) <= half_digit, (table, x, i, value)


def test_spec_mean_torque_at_flat_5A(fine):
    # 3.75 deg and 18.75 deg are nodes of the 0.25 deg grid: the trapezoid over the nodes is the
    # exact integral of the bilinear table. Linear interpolation of T = g'(x) G(i) (quadratic in
    # x) errs on average by h^2/12 * |T_xx| = h^2 G / S^3 at most.
    h = spacing(fine.x)
    k0, k1 = (int(round(np.radians(a) / h)) for a in (3.75, 18.75))
    column = int(np.argmin(np.abs(fine.i - 5.0)))
    assert fine.i[column] == 5.0
    x = fine.x[k0 : k1 + 1]
    table_mean = trapezoid(fine.T_xi[k0 : k1 + 1, column], x) / (x[-1] - x[0])
    exact_mean = (g(x[-1]) - g(x[0])) / (x[-1] - x[0]) * sat_coenergy(5.0)
    assert abs(table_mean - exact_mean) <= 1.001 * h**2 * sat_coenergy(5.0) / S**3
    # The formulas give 4.930 N.m; the spec's "about 4.92" is 0.2 % low (reported).
    assert round(exact_mean, 2) == 4.93
    assert abs(table_mean - 4.92) <= 0.003 * 4.92


def test_fine_grid_interpolation_error(fine, fine_path):
    """The fine preset's promise: bilinear error below 0.1 % of each table's range (psi, T)."""
    assert fine_path.stat().st_size < 4e6
    x = 0.5 * (fine.x[1:] + fine.x[:-1])[:, None]
    i = 0.5 * (fine.i[1:] + fine.i[:-1])[None, :]
    psi = 0.5 * (fine.psi[1:] + fine.psi[:-1])[None, :]
    i_of_psi = current_from_flux(x, psi)
    for table, y, exact in (
        ("psi_xi", i, flux(x, i)),
        ("T_xi", i, torque(x, i)),
        ("i_xpsi", psi, i_of_psi),
        ("T_xpsi", psi, torque(x, i_of_psi)),
    ):
        values = fine.table(table)
        error = np.abs(lookup(fine, table, x, y) - exact).max() / np.ptp(values)
        assert error < 1e-3, (table, error)


# ---- 2. torque = dW'/dx ---------------------------------------------------------------------


def coenergy_derivative_bound(md: machine_data.MachineData) -> np.ndarray:
    """Central-difference truncation h^2/6 |d^3 W'/dx^3| = h^2/6 |g'''| G(i) per current."""
    h = spacing(md.x)
    return h**2 / 6 * abs(G3) * sat_coenergy(md.i)


@pytest.mark.parametrize("which", ["fine", "coarse", "round_trip", "resampled"])
def test_torque_is_position_derivative_of_coenergy(which, request):
    md = request.getfixturevalue(which)
    h = spacing(md.x)
    central = (md.Wc_xi[2:] - md.Wc_xi[:-2]) / (2 * h)
    error = np.abs(central - md.T_xi[1:-1])
    # W' is a cubic in x, so the truncation error equals the bound; printing at %.12g (5e-12
    # relative) adds 2 * 5e-12 max|W'| / (2h) + 5e-12 |T|. The CSV paths add the spline errors
    # in i, (5/384) h_i^4 |f''''|: of T (max|g'| K1 K2^3) and of the integrated psi
    # (max|g'| K1 K2^4 / K2), doubled for the not-a-knot ends: 3e-6 N.m at h_i = 0.125 A,
    # 1.6e-3 N.m at h_i = 0.5 A.
    spline = {"round_trip": 3e-6, "resampled": 1.6e-3}.get(which, 0.0)
    printing = 5e-12 * (np.abs(md.Wc_xi).max() / h + np.abs(md.T_xi[1:-1]))
    tolerance = 1.001 * coenergy_derivative_bound(md)[None, :] + printing + spline
    assert np.all(error <= tolerance), error.max()


# ---- 3. consistency of the derived tables ---------------------------------------------------


def test_current_table_inverts_flux_table(fine):
    # Exact at the nodes: psi(x_k, i_xpsi[k, m]) = psi_m up to the file's %.12g (5e-12 relative).
    x = fine.x[:, None]
    assert np.allclose(flux(x, fine.i_xpsi), fine.psi[None, :], rtol=1e-11, atol=1e-14)
    # Round trip through the bilinear lookup: linear interpolation along psi errs by at most
    # h_psi^2/8 max|d^2 i/d psi^2|, d^2 i/d psi^2 = -psi_ii/psi_i^3 from the formulas.
    i_dense = np.linspace(0.0, 60.0, 6001)[None, :]
    curvature = np.abs(d2flux_di2(x, i_dense) / dflux_di(x, i_dense) ** 3).max()
    bound = spacing(fine.psi) ** 2 / 8 * curvature
    error = np.abs(lookup(fine, "i_xpsi", x, fine.psi_xi) - fine.i[None, :])
    assert error.max() <= bound
    assert error.max() > 0.1 * bound  # the bound is tight, not vacuous


def load_generator():
    spec = importlib.util.spec_from_file_location("gen_machine_data", GENERATOR)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while building
    spec.loader.exec_module(module)
    return module


def test_generator_inversions_reach_round_off():
    """Before printing, i(x, psi) and i(x, T) solve the formulas to ~1e-13 relative."""
    gen = load_generator()
    x = np.radians(np.linspace(0.0, 22.5, 31))
    model = gen.AnalyticMagnetisation(gen.MachineParameters(), x)
    psi = np.broadcast_to(np.linspace(0.0, 1.3, 53), (len(x), 53))
    current = gen.invert_flux(model, psi, I_MAX)
    assert np.allclose(flux(x[:, None], current), psi, rtol=1e-13, atol=0.0)
    target = np.broadcast_to(np.linspace(0.0, 50.0, 41), (len(x), 41))
    current = gen.invert_torque(model, target, I_MAX)
    reachable = (target <= torque(x[:, None], I_MAX)) & (target > 0)
    assert reachable.sum() > 500
    assert np.allclose(torque(x[:, None], current)[reachable], target[reachable], rtol=1e-13)


def test_field_energy_table(fine):
    x = fine.x[:, None]
    exact = fine.psi[None, :] * fine.i_xpsi - coenergy(x, fine.i_xpsi)
    assert np.allclose(fine.Wf_xpsi, exact, rtol=1e-11, atol=1e-11)
    # Against psi*i - W' of the (x, i) tables through the lookup: d^2 Wf/d psi^2 = di/dpsi
    # <= 1/Lq (incremental inductance >= Lq), so the error is at most h_psi^2 / (8 Lq), reached
    # on the unaligned row where Wf = psi^2/(2 Lq); plus the %.12g printing of Wf, W' and psi.
    looked_up = lookup(fine, "Wf_xpsi", x, fine.psi_xi)
    error = np.abs(looked_up - (fine.psi_xi * fine.i[None, :] - fine.Wc_xi))
    printing = 3 * 5e-12 * np.abs(fine.Wc_xi).max()
    assert error.max() <= spacing(fine.psi) ** 2 / (8 * LQ) + printing
    assert error.max() >= 0.9 * spacing(fine.psi) ** 2 / (8 * LQ)


@pytest.mark.parametrize("which", ["fine", "coarse"])
def test_torque_at_constant_flux_is_minus_field_energy_slope(which, request):
    md = request.getfixturevalue(which)
    h = spacing(md.x)
    central = -(md.Wf_xpsi[2:] - md.Wf_xpsi[:-2]) / (2 * h)
    error = np.abs(central - md.T_xpsi[1:-1])
    # Truncation h^2/6 |d^3 Wf/dx^3| = h^2/6 |d^2 T/dx^2| at constant psi, the latter bounded
    # by the table's own second differences / h^2 (50 % margin for their O(h^2) error).
    second_difference = np.abs(md.T_xpsi[2:] - 2 * md.T_xpsi[1:-1] + md.T_xpsi[:-2])
    tolerance = 1.5 * second_difference.max() / 6 + 1e-8
    assert error.max() <= tolerance
    assert error.max() <= 2e-3 * np.ptp(md.T_xpsi)


def test_flux_and_current_for_torque(fine):
    x = fine.x[:, None]
    target = np.broadcast_to(fine.torque, fine.i_xT.shape)
    reach = torque(x, fine.i[-1])
    reachable = (target <= reach) & (reach > 0) & (target > 0)
    # Reachable: exact inversion of the formula; unreachable: clamped at i_max; T = 0: i = 0.
    assert np.allclose(torque(x, fine.i_xT)[reachable], target[reachable], rtol=1e-10, atol=1e-12)
    assert np.all(fine.i_xT[~reachable & (target > 0)] == fine.i[-1])
    assert np.all(fine.i_xT[:, 0] == 0.0)
    assert np.allclose(fine.psi_xT, flux(x, fine.i_xT), rtol=1e-11, atol=1e-14)
    # The flux table psi_xi reproduces the same flux within its interpolation error along i:
    # h_i^2/8 max|psi_ii| = h_i^2/8 K1 K2^2 (at i = 0, aligned).
    psi_lookup = lookup(fine, "psi_xi", x, fine.i_xT)
    assert np.abs(psi_lookup - fine.psi_xT).max() <= spacing(fine.i) ** 2 / 8 * K1 * K2**2
    # And T_xi at the tabulated current gives the target torque within h_i^2/8 max|T_ii|,
    # T_ii = g'(x) ((Lsat - Lq) + K1 K2 e^(-K2 i)).
    torque_lookup = lookup(fine, "T_xi", x, fine.i_xT)
    bound = spacing(fine.i) ** 2 / 8 * (6 / S / 4) * ((LSAT - LQ) + K1 * K2)
    assert np.abs(torque_lookup - target)[reachable].max() <= bound


# ---- 4. user grids via CSV -----------------------------------------------------------------


def test_csv_round_trip_reproduces_analytic_tables(round_trip, fine):
    assert round_trip.source == "user:analytic_shuffled.csv"
    assert np.array_equal(round_trip.x, fine.x) and np.array_equal(round_trip.i, fine.i)
    # psi and T pass through the CSV's %.12g values at the nodes: 1e-11 of the range.
    # W' and the inverted tables come from the cubic splines in i (0.125 A): their error,
    # (5/384) h^4 |f''''| ~ 1e-7 of the range, is given a 1e-6 bound.
    for table in machine_data.TABLES:
        ours, reference = round_trip.table(table), fine.table(table)
        tolerance = 1e-11 if table in ("psi_xi", "T_xi") else 1e-6
        error = np.abs(ours - reference).max() / np.ptp(reference)
        assert error <= tolerance, (table, error)


def test_csv_resampling_error(resampled, fine):
    # psi is cubic and T quadratic in x, so the x splines are exact; in i the cubic spline of a
    # 0.5 A grid errs by (5/384) h^4 |f''''|: K1 K2^4 for psi, max|g'| K1 K2^3 for T; x3 for the
    # not-a-knot ends (the largest derivatives sit at i = 0).
    h = 0.5
    bounds = {"psi_xi": 3 * 5 / 384 * h**4 * K1 * K2**4, "T_xi": 3 * 5 / 384 * h**4 * (6 / S / 4) * K1 * K2**3}
    for table, bound in bounds.items():
        error = np.abs(resampled.table(table) - fine.table(table)).max()
        assert error <= bound, (table, error, bound)


def test_csv_with_decreasing_flux_names_the_row(data_dir):
    exported = data_dir / "to_break.csv"
    generate("--grid", "coarse", "--to-csv", exported)
    lines = exported.read_text().splitlines()
    bad_line = 200  # 1-based line in the CSV
    fields = lines[bad_line - 1].split(",")
    fields[2] = "0.001"  # far below its neighbour at i - 0.5 A
    lines[bad_line - 1] = ",".join(fields)
    broken = data_dir / "broken.csv"
    broken.write_text("\n".join(lines) + "\n")
    result = run_generator("--grid", "coarse", "--from-csv", broken, "-o", data_dir / "no.txt")
    assert result.returncode != 0
    message = result.stderr.strip()
    assert len(message.splitlines()) == 1
    assert f"{broken}:{bad_line}:" in message and "increase" in message


def test_csv_not_covering_the_half_pitch_is_refused(data_dir):
    exported = data_dir / "shifted.csv"
    generate("--grid", "coarse", "--theta-offset-deg", "45", "--to-csv", exported)
    result = run_generator("--grid", "coarse", "--from-csv", exported, "-o", data_dir / "no.txt")
    assert result.returncode != 0
    assert str(exported) in result.stderr and "[0, S]" in result.stderr
    # With the matching offset the same file works.
    generate("--grid", "coarse", "--from-csv", exported, "--theta-offset-deg", "45", "-o", data_dir / "yes.txt")


def test_csv_with_a_missing_point_is_refused(data_dir):
    exported = data_dir / "holes.csv"
    generate("--grid", "coarse", "--to-csv", exported)
    lines = exported.read_text().splitlines()
    holes = data_dir / "holes_cut.csv"
    holes.write_text("\n".join(lines[:100] + lines[101:]) + "\n")
    result = run_generator("--grid", "coarse", "--from-csv", holes, "-o", data_dir / "no.txt")
    assert result.returncode != 0 and str(holes) in result.stderr
    assert "rectangular" in result.stderr


# ---- 5. the reader ---------------------------------------------------------------------------


def test_reader_header_and_geometry(fine):
    assert fine.name == "generic 12/8 SRM, analytic Torrey-type model (srm-cosim defaults)"
    assert (fine.phases, fine.stator_poles, fine.rotor_poles) == (3, 12, 8)
    assert fine.half_pitch == pytest.approx(S, rel=1e-15)
    assert fine.stroke == pytest.approx(np.radians(15.0), rel=1e-15)
    assert fine.x[-1] == pytest.approx(S, rel=1e-15)
    assert fine.psi[-1] == pytest.approx(flux(S, I_MAX), rel=1e-11)
    assert fine.torque[-1] == pytest.approx(fine.T_xi.max(), rel=1e-11)


HISTORICAL_CASES = [
    "wrong first line",
    "missing table",
    "row with too few numbers",
    "NaN value",
    "non-monotone axis",
    "psi not increasing in i",
    "missing end",
    "wrong unit",
    "table size not matching its axes",
]


@pytest.mark.robustness
def test_the_c_loader_names_file_line_and_expectation_of_each_fault(open_fmu, plant_fmu, coarse_path, data_dir):
    """The C loader is the format's only validator: SRMPlant, given a corrupted copy of the
    generator's file as its machine_data parameter, refuses it with "<file>:<line>: <expected>"."""
    open_fmu(plant_fmu, {"machine_data": str(coarse_path)}).close()  # the good file loads
    cases = corruption_cases(coarse_path.read_text())
    assert [case.label for case in cases[: len(HISTORICAL_CASES)]] == HISTORICAL_CASES
    assert len({case.label for case in cases}) == len(cases) >= 40
    for number, case in enumerate(cases):
        path = data_dir / f"corrupt_{number}.txt"
        path.write_text(case.text)
        with pytest.raises(FmuCallError) as failure:
            open_fmu(plant_fmu, {"machine_data": str(path)})
        expected = f"invalid machine data: {path}:{case.line}: {case.expected}"
        assert any(m.endswith(expected) for m in failure.value.messages), (case.label, expected, failure.value.messages)


def test_the_reader_names_file_and_line_where_a_file_does_not_parse(coarse_path, data_dir):
    cases = {case.label: case for case in corruption_cases(coarse_path.read_text())}
    for label in (
        "wrong first line",
        "row with too few numbers",
        "missing end",
        "axis value not a number",
        "file cut inside a table",
        "unknown record",
        "row with too many numbers",
    ):
        path = data_dir / "unparsable.txt"
        path.write_text(cases[label].text)
        with pytest.raises(MachineDataError) as failure:
            machine_data.load(path)
        assert str(failure.value).startswith(f"{path}:{cases[label].line}: "), (label, str(failure.value))
        assert failure.value.line == cases[label].line


def test_the_reader_leaves_the_format_rules_to_the_c_loader(coarse_path, data_dir):
    """One validator: a file that parses but breaks a rule (here psi falling in i) is read as it is."""
    case = next(c for c in corruption_cases(coarse_path.read_text()) if c.label == "psi not increasing in i")
    path = data_dir / "psi_falls.txt"
    path.write_text(case.text)
    md = machine_data.load(path)
    assert np.any(np.diff(md.psi_xi[9]) <= 0.0)


def test_reader_accepts_the_written_file_unchanged(coarse, data_dir):
    path = data_dir / "rewritten.txt"
    machine_data.write(path, coarse, comments=["rewritten by the tests"])
    again = machine_data.load(path)
    for axis in machine_data.AXIS_UNITS:  # axes are written to round-trip exactly
        assert np.array_equal(again.axis(axis), coarse.axis(axis))
    for table in machine_data.TABLES:
        assert np.array_equal(again.table(table), coarse.table(table))


def test_fold_position_and_torque_sign(fine):
    x = np.array([0.1, S - 0.1, S + 0.1, 2 * S - 0.1, -0.1, 0.1 + 6 * S, 0.1 - 4 * S])
    folded, sign = fold_position(fine, x)
    assert np.allclose(folded, [0.1, S - 0.1, S - 0.1, 0.1, 0.1, 0.1, 0.1], atol=1e-14)
    assert sign.tolist() == [1, 1, -1, -1, -1, 1, 1]


def test_lookup_extends_the_edge_cell_and_clamps_x(coarse):
    row, last = 7, len(coarse.psi) - 1
    beyond = coarse.psi[-1] + 0.3
    low, high = coarse.i_xpsi[row, last - 1], coarse.i_xpsi[row, last]
    slope = (high - low) / (coarse.psi[last] - coarse.psi[last - 1])
    value = lookup(coarse, "i_xpsi", coarse.x[row], beyond)
    assert value == pytest.approx(high + slope * 0.3, rel=1e-12)
    assert lookup(coarse, "psi_xi", -0.2, 5.0) == lookup(coarse, "psi_xi", 0.0, 5.0)
    assert lookup(coarse, "psi_xi", S + 0.2, 5.0) == lookup(coarse, "psi_xi", S, 5.0)
    # Inside a cell the lookup is bilinear: exact for psi = Lq i on the unaligned row.
    assert lookup(coarse, "psi_xi", 0.0, 3.3) == pytest.approx(LQ * 3.3, rel=1e-12)


# ---- 6. the reference plant solver -----------------------------------------------------------


def rl_current_carrier(duty: float, periods: int, Ts: float = 1e-4) -> np.ndarray:
    """Exact R-L current with centre-aligned PWM, freewheel (v = 0) outside the pulse."""
    current, samples = 0.0, []
    for _ in range(periods):
        for length, voltage in ((0.5 * (1 - duty) * Ts, 0.0), (duty * Ts, U_DC), (0.5 * (1 - duty) * Ts, 0.0)):
            steady = voltage / R_PHASE
            current = steady + (current - steady) * math.exp(-R_PHASE * length / LQ)
        samples.append(current)
    return np.array(samples)


@pytest.mark.slow
@pytest.mark.parametrize("pwm", ["carrier", "average"])
def test_reference_plant_locked_unaligned_rl_current(fine, pwm):
    # At x = 0 psi = Lq i exactly, so the phase is a linear R-L circuit.
    periods, duty = 200, 0.05
    duties = np.zeros((periods, 3))
    duties[:, 0] = duty
    result = reference_plant.simulate(fine, duties, theta0=0.0, omega0=0.0, speed_mode="held", pwm=pwm, max_step=1e-6)
    t = result["t"]
    if pwm == "carrier":
        exact = rl_current_carrier(duty, periods)
    else:
        exact = duty * U_DC / R_PHASE * (1 - np.exp(-R_PHASE * t / LQ))
    assert np.abs(result["i"][:, 0] - exact).max() <= 1e-4 * np.abs(exact).max()
    assert np.all(result["i"][:, 1:] == 0.0)  # phases 2, 3 stay clamped at zero flux
    assert np.abs(result["T_e"]).max() <= 1e-9


def commutation_duties(md, omega: float, periods: int, Ts: float = 1e-4, duty_on: float = 0.25) -> np.ndarray:
    """Open-loop pattern at held speed: duty_on for 0 <= x < 12 deg, demagnetise (-1) to S."""
    duties = np.zeros((periods, 3))
    for k in range(periods):
        theta = omega * k * Ts
        for p in range(3):
            x = np.degrees((theta - p * md.stroke) % (2 * md.half_pitch))
            duties[k, p] = duty_on if x < 12.0 else (-1.0 if x < 22.5 else 0.0)
    return duties


@pytest.mark.parametrize("speed_mode", ["held", "free"])
def test_reference_plant_energy_balance(fine, speed_mode):
    omega = rpm_to_rad_per_s(400.0)
    duties = commutation_duties(fine, omega, periods=200)
    result = reference_plant.simulate(fine, duties, omega0=omega, speed_mode=speed_mode, pwm="carrier", max_step=1e-6)
    assert result["i"].max() > 3.0  # a real excitation, with demagnetisation
    psi = result["psi"]
    demagnetised = [np.any(psi[np.argmax(psi[:, p] > 0.1) :, p] == 0.0) and psi[:, p].max() > 0.1 for p in range(3)]
    assert any(demagnetised)  # the zero-flux clamp was hit
    e_in = result["E_in"][-1]
    residual = e_in - result["E_cu"][-1] - result["E_mech"][-1] - (result["W_f"][-1] - result["W_f_initial"])
    # Table consistency (T_xpsi vs -dWf/dx, i_xpsi vs dWf/dpsi) is ~1e-4 on the fine grid.
    assert abs(residual) <= 1e-3 * e_in
    # Per-period means integrate to the running integrals.
    assert np.sum(result["i2_mean"]) * 1e-4 * R_PHASE == pytest.approx(result["E_cu"][-1], rel=1e-9)
    if speed_mode == "free":
        # J d omega/dt = T_e - B omega: the speed change is the mean net torque over J.
        net = np.sum(result["T_e_mean"]) * 1e-4 - 0.005 * trapezoid(
            np.r_[omega, result["omega"]], np.r_[0.0, result["t"]]
        )
        assert result["omega"][-1] - omega == pytest.approx(net / 0.01, rel=1e-3)


# ---- the C loader's number parser ---------------------------------------------------------------
TABLES = ("psi_xi", "T_xi", "Wc_xi", "i_xpsi", "T_xpsi", "Wf_xpsi", "psi_xT", "i_xT")


@pytest.fixture(scope="module")
def md_dump(tmp_path_factory) -> Path:
    """tests/c/md_dump.c with the loader, compiled as the FMUs are (build_fmu's compile_program)."""
    sys.path.insert(0, str(ROOT / "build_scripts"))
    import build_fmu

    out = tmp_path_factory.mktemp("md_dump") / "md_dump"
    machine = ROOT / "fmu_src" / "machine"
    sources = [ROOT / "tests" / "c" / "md_dump.c", machine / "machine_data.c"]
    return build_fmu.compile_program(sources, out, include=[machine], libs=["-lm"], host=False)


def c_tables(md_dump: Path, path: Path, source: str = "text") -> dict[str, np.ndarray]:
    """The tables as the C loader read them, having read them from `source` (text or packed)."""
    proc = subprocess.run([str(md_dump), str(path)], capture_output=True, text=True, check=True)
    lines = proc.stdout.splitlines()
    assert lines[-1] == f"source {source}"
    return {line.split()[0]: np.array([float.fromhex(v) for v in line.split()[1:]]) for line in lines[:-1]}


def assert_tables_read_as_python_reads_them(md_dump: Path, path: Path) -> None:
    ours, theirs = c_tables(md_dump, path), machine_data.load(path)
    for name in TABLES:
        expected = theirs.table(name).ravel()
        assert ours[name].tobytes() == expected.tobytes(), (name, np.flatnonzero(ours[name] != expected)[:5])


def test_the_c_loader_reads_every_shipped_number_as_strtod_does(md_dump, fine_path, coarse_path):
    """The loader's fast path (Clinger's: at most 15 digits, exponent within 22) gives the
    correctly rounded double Python's float() gives, for every number of both grids."""
    for path in (fine_path, coarse_path):
        assert_tables_read_as_python_reads_them(md_dump, path)


def test_the_c_loader_reads_awkward_numbers_as_strtod_does(md_dump, coarse_path, tmp_path):
    """A table (T_xi, no ordering rule) rewritten with numbers on and off the fast path: 16 and 17
    digits, large and tiny exponents, subnormals, signs, a bare point, leading zeros, -0."""
    rng = np.random.default_rng(11)
    awkward = [
        "1.2345678901234567",
        "-0",
        "+1.5",
        "1.",
        ".5",
        "-.25",
        "1e-300",
        "4.9e-324",
        "2.2250738585072014e-308",
        "1.7976931348623157e308",
        "123456789012345678",
        "0.000000000000000000001",
        "1E5",
        "2.5e+22",
        "2.5e23",
        "9007199254740993",
        "000123.4500",
        "0.1",
        "0.3",
        "1e22",
        "1e-22",
        "1e23",
        "123456789012345e-22",
        "1234567890123456e-10",
        "-7.0000000000000001",
        "0e999",
        "5e-1",
        "100000000000000000000000",
    ]
    text = coarse_path.read_text().splitlines()
    header = next(k for k, line in enumerate(text) if line.startswith("table T_xi "))
    columns = int(text[header].split()[-1])
    for row in range(1, 9):  # eight rows: the awkward ones, then random doubles at every precision
        values = [f"{v:.{rng.integers(1, 18)}g}" for v in rng.standard_normal(columns) * 10.0 ** rng.integers(-30, 30)]
        if row == 1:
            values[: len(awkward)] = awkward
        text[header + row] = " ".join(values)
    path = tmp_path / "awkward.txt"
    path.write_text("\n".join(text) + "\n")
    assert_tables_read_as_python_reads_them(md_dump, path)
    assert np.signbit(c_tables(md_dump, path)["T_xi"][1]) and c_tables(md_dump, path)["T_xi"][1] == 0.0


# ---- the packed form next to the text (build_fmu.packed_machine_data) ----------------------------


@pytest.fixture(scope="module")
def packed_copy(tmp_path_factory, coarse_path) -> Path:
    """The coarse grid with its packed form next to it, as an FMU ships them."""
    sys.path.insert(0, str(ROOT / "build_scripts"))
    import build_fmu

    folder = tmp_path_factory.mktemp("packed")
    text = folder / "machine_data.txt"
    text.write_bytes(coarse_path.read_bytes())
    build_fmu.packed_machine_data(text, folder / "build")
    assert (folder / "machine_data.bin").is_file()
    return text


def test_the_packed_form_gives_the_tables_the_text_gives(md_dump, packed_copy):
    packed = c_tables(md_dump, packed_copy, source="packed")
    for name, values in c_tables_without_packed(md_dump, packed_copy).items():
        assert packed[name].tobytes() == values.tobytes(), name


def c_tables_without_packed(md_dump: Path, text: Path) -> dict[str, np.ndarray]:
    alone = text.parent / "alone" / text.name
    alone.parent.mkdir(exist_ok=True)
    alone.write_bytes(text.read_bytes())
    return c_tables(md_dump, alone, source="text")


@pytest.mark.parametrize("damage", ["text edited", "packed truncated", "packed byte flipped", "packed of other text"])
def test_a_packed_form_that_does_not_fit_its_text_is_not_taken(md_dump, packed_copy, tmp_path, damage):
    """The loader reads the text itself, and gets what the text says, when the packed form next to
    it is of another text (one number changed, or another file's) or is damaged."""
    text, packed = tmp_path / "machine_data.txt", tmp_path / "machine_data.bin"
    lines = packed_copy.read_text().splitlines()
    row = next(k for k, line in enumerate(lines) if line.startswith("table T_xi ")) + 1
    data = packed_copy.with_suffix(".bin").read_bytes()
    if damage == "text edited":
        values = lines[row].split()
        values[3] = repr(float(values[3]) + 0.5)
        lines[row] = " ".join(values)
    elif damage == "packed truncated":
        data = data[:-9]
    elif damage == "packed byte flipped":
        data = data[: len(data) // 2] + bytes([data[len(data) // 2] ^ 1]) + data[len(data) // 2 + 1 :]
    else:  # a packed form of the fine grid next to the coarse text
        sys.path.insert(0, str(ROOT / "build_scripts"))
        import build_fmu

        other = tmp_path / "other" / "machine_data.txt"
        other.parent.mkdir()
        other.write_bytes(machine_data_text("fine", tmp_path))
        data = build_fmu.packed_machine_data(other, tmp_path / "build").read_bytes()
    text.write_text("\n".join(lines) + "\n")
    packed.write_bytes(data)
    ours = c_tables(md_dump, text, source="text")
    expected = machine_data.load(text)
    for name in TABLES:
        assert ours[name].tobytes() == expected.table(name).ravel().tobytes(), name


def machine_data_text(grid: str, folder: Path) -> bytes:
    path = folder / f"{grid}.txt"
    generate("--grid", grid, "-o", path)
    return path.read_bytes()


def test_an_fmu_steps_the_same_with_and_without_its_packed_tables(plant_fmu, tmp_path):
    """SRMPlant from a copy of its unpacked folder without resources/machine_data.bin (the text
    parsed) and from the folder as shipped (the packed form taken): the same outputs, bit for bit."""
    from importers import copy_unpacked
    from srm_cosim.fmi.fmu import Fmu

    copy = copy_unpacked(plant_fmu, tmp_path / "fmu")
    (copy / "resources" / "machine_data.bin").unlink()
    outputs = []
    for unzipdir in (None, copy):
        with Fmu(plant_fmu, "plant", unzipdir=unzipdir) as fmu:
            fmu.initialize({"omega_0": 30.0}, 0.0, 1.0)
            names = [v.name for v in fmu.model_description.modelVariables if v.causality == "output"]
            for k in range(300):
                fmu.set_reals(["duty[1]", "duty[2]"], [0.8 if k % 7 < 4 else -0.3, 0.5])
                fmu.do_step(1e-4)
            outputs.append(fmu.get_reals(names))
    assert outputs[0] == outputs[1]
