"""The finite-element machine (docs/machine-fea.md): the FE model against known answers, the
committed data files in both FMUs, the `--machine` resolver, and the closed loop on the machine.

The FE tests need the `fea` extra (NGSolve) and are skipped without it; they run the model on
coarse meshes and a few points (the committed data comes from the full run of
build_scripts/gen_machine_fea.py). Everything else reads the committed files only.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.machine import data as machine_data
from srm_cosim.machine.catalogue import MachineError, resolve
from srm_cosim.machine.data import lookup

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "build_scripts"))
import fea_model  # noqa: E402
import gen_machine_fea  # noqa: E402

MACHINES = ROOT / "python_harness" / "srm_cosim" / "machine" / "fea"
GEOMETRY = MACHINES / "fea_12_8.toml"
FINE, COARSE, FE_CSV = MACHINES / "fea_12_8.txt", MACHINES / "fea_12_8_coarse.txt", MACHINES / "fea_12_8_fe.csv"
S_DEG = 22.5

HAVE_NGSOLVE = importlib.util.find_spec("ngsolve") is not None
needs_fe = pytest.mark.skipif(
    not HAVE_NGSOLVE, reason="NGSolve is not installed (pip install -e '.[fea]'): the FE model cannot run"
)


@pytest.fixture(scope="module")
def geometry() -> fea_model.Geometry:
    return fea_model.load_geometry(GEOMETRY)[0]


@pytest.fixture(scope="module")
def fe() -> dict[str, np.ndarray]:
    return gen_machine_fea.read_fe_csv(FE_CSV)


@pytest.fixture(scope="module")
def fine() -> machine_data.MachineData:
    return machine_data.load(FINE)


# ---- the committed data ----------------------------------------------------------------------


def test_committed_tables_are_the_fe_results(fine, fe):
    """The plant's table passes through every FE point (the splines interpolate): psi_xi at the
    FE positions (every 0.75 deg, on the 0.25 deg grid) and currents (multiples of 0.125 A)."""
    rows = [int(np.argmin(np.abs(np.degrees(fine.x) - x))) for x in fe["x_deg"]]
    cols = [int(np.argmin(np.abs(fine.i - i))) for i in fe["current"]]
    assert np.allclose(np.degrees(fine.x[rows]), fe["x_deg"], atol=1e-9)
    assert np.allclose(fine.i[cols], fe["current"], atol=1e-12)
    assert np.allclose(fine.psi_xi[np.ix_(rows, cols)], fe["psi"], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("path", [FINE, COARSE], ids=["fine", "coarse"])
def test_committed_tables_monotone_and_torque_from_coenergy(path):
    md = machine_data.load(path)
    assert np.all(np.diff(md.psi_xi, axis=1) > 0) and np.all(np.diff(md.i_xpsi, axis=1) > 0)
    # T = dW'/dx: its integral over 0..S at each current is W'(S, i) - W'(0, i) (Simpson on the
    # uniform x grid; the spline is smooth enough that the quadrature error is far below 1e-4)
    h = md.x[1] - md.x[0]
    n = len(md.x) - 1
    if n % 2 == 0:
        weights = np.ones(n + 1)
        weights[1:-1:2], weights[2:-1:2] = 4, 2
        integral = h / 3 * (weights[:, None] * md.T_xi).sum(axis=0)
    else:
        integral = np.trapezoid(md.T_xi, md.x, axis=0)
    difference = md.Wc_xi[-1] - md.Wc_xi[0]
    scale = np.abs(md.Wc_xi[-1]).max()
    assert np.abs(integral - difference).max() < (1e-4 if n % 2 == 0 else 2e-3) * scale
    # the symmetry psi(2S - x) = psi(x) makes dpsi/dx and so T vanish at x = 0 and S
    assert np.abs(md.T_xi[[0, -1]]).max() < 1e-9 * np.abs(md.T_xi).max()


def test_committed_coenergy_and_stress_torques_agree(fe):
    """On every FE node, dW'/dx of the psi splines and Arkkio's Maxwell-stress torque (an
    independent post-processing of each field) differ by less than 2 % of the peak torque; the
    field co-energy and the integral of psi over i agree too."""
    agreement = gen_machine_fea.torque_agreement(fe)
    print(agreement)
    assert agreement["max_dev_over_peak"] < 0.02
    assert agreement["coenergy_field_vs_integral"] < 0.01


def test_header_records_geometry_and_generator(fine):
    text = FINE.read_text().splitlines()[:12]
    assert any(f"geometry fea_12_8.toml sha256 {gen_machine_fea.file_hash(GEOMETRY)}" in line for line in text)
    assert any("generator version" in line and "fea_model.py" in line for line in text)
    assert fine.source is not None and "NGSolve" in fine.source
    assert (fine.phases, fine.stator_poles, fine.rotor_poles) == (3, 12, 8)


def test_both_fmus_load_the_committed_files(open_fmu, plant_fmu, controller_fmu, fine):
    """The C loader (the format's validator) accepts both files, and the plant computes with the
    FEA machine: locked at phase 1's aligned position under +U_dc its current follows i(x, psi)
    of the FEA table, not the analytic machine's."""
    open_fmu(controller_fmu, {"machine_data": str(COARSE)})
    plant = open_fmu(
        plant_fmu,
        {"machine_data": str(FINE), "speed_mode": 1, "omega_set": 0.0, "theta_0": math.radians(S_DEG), "R": 1.86},
    )
    plant.set({"duty[1]": 1.0})
    for _ in range(20):
        plant.do_step(1e-4)
    psi, current = plant.get("psi[1]"), plant.get("i[1]")
    assert psi > 0.3  # deep into the knee of the aligned curve
    assert current == pytest.approx(lookup(fine, "i_xpsi", math.radians(S_DEG), psi), rel=1e-9)
    analytic = open_fmu(plant_fmu, {"speed_mode": 1, "omega_set": 0.0, "theta_0": math.radians(S_DEG), "R": 1.86})
    analytic.set({"duty[1]": 1.0})
    for _ in range(20):
        analytic.do_step(1e-4)
    assert abs(analytic.get("i[1]") - current) > 0.05 * current


# ---- the resolver ------------------------------------------------------------------------------


def test_resolve_names_and_files(tmp_path):
    assert resolve("analytic").overrides() == {}
    fea = resolve("fea")
    assert fea.plant_data == FINE.resolve() and fea.controller_data == COARSE.resolve()
    assert fea.overrides()["plant"] == {"R": 1.86, "machine_data": str(FINE.resolve())}
    assert fea.overrides()["controller"]["machine_data"] == str(COARSE.resolve())
    own = resolve(FINE)
    assert own.plant_data == own.controller_data == FINE.resolve() and own.parameters == {}
    with pytest.raises(MachineError, match="--machine nope: expected analytic or fea or the path"):
        resolve("nope")


def test_table_refuses_an_unknown_machine_in_one_line():
    done = subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "table", "--machine", "no_such_machine.txt", "--output", "/none"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "--machine no_such_machine.txt" in done.stderr


# ---- the closed loop on the FEA machine ----------------------------------------------------------


def test_closed_loop_on_the_fea_machine_all_methods_and_speeds(plant_fmu, controller_fmu):
    """All four methods at 200/400/800 rpm on the FEA machine: every run completes with figures,
    the speed loop keeps the speed near its reference (a few per cent: DITC's hysteresis band
    leaves it 2 % off at 200 rpm, as 1 % on the analytic machine; the others stay within 1 %), and
    the mean torque carries the load plus friction."""
    from srm_cosim.drive.operating_point import LOAD
    from srm_cosim.paper.table import run_all, table_rows

    machine = resolve("fea")
    runs = run_all(plant=plant_fmu, controller=controller_fmu, progress=False, overrides=machine.overrides())
    rows = table_rows(runs)
    assert len(rows) == 12
    for r in rows:
        omega = r["speed_rpm"] * math.pi / 30
        limit = 0.05 if r["method"] == "DITC" else 0.01
        assert abs(r["speed_error_rpm"]) < limit * r["speed_rpm"], r
        assert r["T_avg"] == pytest.approx(LOAD + 0.005 * omega, rel=0.005), r
        assert 0 < r["i_peak"] < 30.0, r


def test_two_machine_table_side_by_side_with_each_machines_copper_bound(plant_fmu, controller_fmu, tmp_path):
    """`table --machine analytic --machine fea`: one table per machine and machines.md with both,
    including each machine's static copper-loss bound, which is the study's bound on that machine's
    own plant tables and lies below the I_cu of PWM-DITC and DPTC (both make the torque at every
    angle, the bound's premise)."""
    from srm_cosim.cli.table import run_machine_tables
    from srm_cosim.fmi.fmu import unpacked
    from srm_cosim.paper.bound import copper_bound, operating_torque

    machines = [resolve("analytic"), resolve("fea")]
    tables = run_machine_tables(
        tmp_path,
        machines=machines,
        plant=plant_fmu,
        controller=controller_fmu,
        speeds=(200.0,),
        methods=(3, 4),
        progress=False,
    )
    text = (tmp_path / "machines.md").read_text()
    assert (tmp_path / "analytic" / "table.csv").is_file() and (tmp_path / "fea" / "table.csv").is_file()
    shipped = Path(unpacked(plant_fmu)) / "resources" / "machine_data.txt"
    for machine, data in zip(machines, (shipped, FINE)):
        bound = copper_bound(machine_data.load(data), operating_torque(200.0))["I_cu"]
        assert f"{bound:.4f}" in text, machine.label
        for row in tables[machine.label]:
            assert row["I_cu"] > bound, (machine.label, row["method"])


# ---- the FE model against known answers (needs NGSolve) ------------------------------------------

MU_R_LINEAR = 1e4


@needs_fe
@pytest.mark.slow
def test_linear_aligned_inductance_matches_the_magnetic_circuit(geometry):
    import fea_reference

    problem = fea_model.Problem(geometry.scaled_mesh(1.5), S_DEG, linear_mu_r=MU_R_LINEAR)
    L_fe = problem.solve(1.0).psi
    circuit = fea_reference.aligned_inductance_circuit(geometry, MU_R_LINEAR)
    print(f"aligned, mu_r = {MU_R_LINEAR:g}: FE {L_fe * 1e3:.2f} mH, circuit {circuit['L'] * 1e3:.2f} mH ({circuit})")
    assert L_fe == pytest.approx(circuit["L"], rel=0.03)


@needs_fe
@pytest.mark.slow
def test_linear_unaligned_inductance_matches_finite_differences(geometry):
    """Unaligned, the flux leaves the pole face for the rotor core, the rotor-pole flanks and the
    neighbouring stator poles: the reference is an independent finite-difference solution with
    infinitely permeable iron (fea_reference.inductance_fd), extrapolated in its grid step
    (its staircased iron boundaries converge at first order)."""
    import fea_reference

    problem = fea_model.Problem(geometry.scaled_mesh(1.5), 0.0, linear_mu_r=MU_R_LINEAR)
    L_fe = problem.solve(1.0).psi
    coarse, fine_ = (fea_reference.inductance_fd(geometry, 0.0, h) for h in (0.2e-3, 0.1e-3))
    extrapolated = 2 * fine_ - coarse
    print(f"unaligned: FE {L_fe * 1e3:.3f} mH, FD {coarse * 1e3:.3f}, {fine_ * 1e3:.3f} -> {extrapolated * 1e3:.3f} mH")
    assert L_fe == pytest.approx(extrapolated, rel=0.03)


@needs_fe
@pytest.mark.slow
def test_mesh_convergence_of_aligned_flux_at_rated_current(geometry):
    """psi(S, 5 A) on the committed mesh and two coarser ones (sizes x 1.41, x 2): each
    refinement changes it by less than 0.5 %, and the committed FE data is the finest value."""
    values = [fea_model.Problem(geometry.scaled_mesh(f), S_DEG).solve(5.0).psi for f in (2.0, math.sqrt(2), 1.0)]
    changes = [abs(b - a) / b for a, b in zip(values, values[1:])]
    print("psi(S, 5 A):", values, "changes:", changes)
    assert max(changes) < 0.005
    fe = gen_machine_fea.read_fe_csv(FE_CSV)
    committed = fe["psi"][-1, int(np.argmin(np.abs(fe["current"] - 5.0)))]
    assert committed == pytest.approx(values[-1], rel=1e-6)


@needs_fe
@pytest.mark.slow
def test_coenergy_and_stress_torque_agree_and_torque_is_antisymmetric(geometry):
    """At two positions and two currents, dW'/dx from the field co-energy at x -/+ 0.5 deg
    against Arkkio's torque at x (< 2 % of the peak); and T(2S - x) = -T(x) from separate meshes."""
    g = geometry.scaled_mesh(2.0)
    currents = (3.0, 8.0)
    peak = 0.0
    deviations = []
    for x in (9.0, 16.0):
        minus, centre, plus = (fea_model.sweep_position(g, x + d, currents) for d in (-0.5, 0.0, 0.5))
        mirrored = fea_model.sweep_position(g, 2 * S_DEG - x, currents)
        for k in range(len(currents)):
            coenergy = (plus[k].coenergy - minus[k].coenergy) / math.radians(1.0)
            stress = centre[k].torque_mst
            peak = max(peak, abs(stress))
            deviations.append(abs(coenergy - stress))
            assert mirrored[k].torque_mst == pytest.approx(-stress, rel=0.01)
    print("co-energy vs stress torque, max deviation", max(deviations), "of peak", peak)
    assert max(deviations) < 0.02 * peak


@needs_fe
@pytest.mark.slow
def test_reduced_generator_run_writes_files_both_fmus_load(tmp_path, open_fmu, plant_fmu, controller_fmu):
    text = GEOMETRY.read_text()
    lines = ["x_step_deg = 11.25" if line.startswith("x_step_deg") else line for line in text.splitlines()]
    lines = [
        "currents_A = [0.0, 1.0, 2.0, 3.5, 5.0, 7.5, 10.0]" if line.startswith("currents_A") else line for line in lines
    ]
    small = tmp_path / "small.toml"
    small.write_text("\n".join(lines) + "\n")
    done = subprocess.run(
        [sys.executable, str(ROOT / "build_scripts" / "gen_machine_fea.py"), str(small), "--mesh-factor", "3", "-q"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    for path in (tmp_path / "small.txt", tmp_path / "small_coarse.txt"):
        open_fmu(plant_fmu, {"machine_data": str(path)})
        open_fmu(controller_fmu, {"machine_data": str(path)})
    fe = gen_machine_fea.read_fe_csv(tmp_path / "small_fe.csv")
    assert fe["psi"].shape == (3, 7) and np.all(np.diff(fe["psi"], axis=1) > 0)
