"""The reference cases (srm_cosim.traces.store, reference_cases) and `srm-cosim verify`: every shipped
case passes on the FMUs under test (independent importers reproduce the single-FMU cases:
tests/test_reference_importers.py), physically different models and wrong couplings are caught at
the right signal and time, the references regenerate byte for byte, and unusable input exits 2 without a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.cosim.results import write_csv
from srm_cosim.drive.run import run_drive
from srm_cosim.machine.speed import rpm_to_rad_per_s
from srm_cosim.traces.cases import CONTROLLER_CASES, drive_cases
from srm_cosim.traces.compare import read_options, read_trace
from srm_cosim.traces.run import assign_roles, check_case, run_single
from srm_cosim.traces.store import (
    REFERENCES,
    Case,
    ReferenceCaseError,
    copy_case,
    find_cases,
    read_scenario,
    scenario_text,
)
from srm_cosim.traces.update import start_value, update
from srm_cosim.traces.verify import outcome_line, verify

CASES = find_cases(REFERENCES)
SINGLE = [c for c in CASES if not c.is_drive]


def case_named(name: str) -> Case:
    return next(c for c in CASES if c.name == name)


@pytest.fixture
def ours(plant_fmu, controller_fmu) -> dict[str, Path]:
    return {"plant": plant_fmu, "controller": controller_fmu}


def roles_of(case: Case, ours: dict[str, Path]) -> dict[str, Path]:
    roles = assign_roles(case, [ours["plant"], ours["controller"]])
    assert roles is not None
    return roles


def cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, **(env or {})},
    )


# ---------------------------------------------------------------------------------- the shipped cases
def test_the_case_set_is_complete():
    names = {c.name for c in CASES}
    plant = {f"SRMPlant/held_{rpm}rpm_{pwm}" for rpm in (200, 400, 800) for pwm in ("carrier", "average")}
    methods = ("ditc", "fcs-mptc", "pwm-ditc", "dptc")
    controller = {f"DPTCController/{m}_400rpm" for m in methods} | {"DPTCController/dptc_800rpm"}
    drive = {f"drive/{m}_{rpm}rpm" for m in methods for rpm in (200, 400, 800)} | {"drive/dptc_speed_and_load_steps"}
    assert names == plant | controller | drive


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_every_shipped_case_passes_strict_on_the_fmus_under_test(case, ours):
    outcome = check_case(case, roles_of(case, ours))
    assert outcome.passed, outcome_line(outcome)


def test_the_committed_size_stays_small():
    files = [p for p in REFERENCES.rglob("*") if p.is_file()]
    total = sum(p.stat().st_size for p in files)
    print(f"references: {len(files)} files, {total / 1e6:.2f} MB")
    assert total < 3e6


@pytest.mark.parametrize("case", [c for c in SINGLE if c.model == "SRMPlant"], ids=lambda c: c.name)
def test_plant_cases_exercise_conduction_and_the_diode_clamp(case):
    """Every phase conducts into the drive's working current, then under -1 its flux falls to
    exactly zero and stays there (the clamp), while the current is exactly zero too."""
    ref = read_trace(case.folder / "SRMPlant_ref.csv")
    duties = read_trace(case.folder / "SRMPlant_in.csv")
    for p in (1, 2, 3):
        i, psi = ref[f"i[{p}]"], ref[f"psi[{p}]"]
        assert i.max() > 4.0
        # the duty applied over the step that ended at each row
        demagnetising = duties[f"duty[{p}]"][:-1] == -1.0
        clamped = demagnetising & (psi[1:] == 0.0)
        assert clamped.sum() >= 5, f"phase {p} never reaches the clamp"
        assert np.all(i[1:][clamped] == 0.0)
        assert np.all(psi >= 0.0) and np.all(i >= 0.0)


def test_dptc_falls_back_at_800_rpm_within_its_case_and_not_at_400():
    fast = read_trace(case_named("DPTCController/dptc_800rpm").folder / "DPTCController_ref.csv")
    slow = read_trace(case_named("DPTCController/dptc_400rpm").folder / "DPTCController_ref.csv")
    assert np.any(fast["strategy"] == 3) and np.any(fast["strategy"] == 4)
    print(
        f"DPTC in its PWM-DITC fallback: 800 rpm {np.mean(fast['strategy'] == 3):.0%}, 400 rpm "
        f"{np.mean(slow['strategy'] == 3):.0%} of the points"
    )
    assert np.mean(fast["strategy"] == 3) > np.mean(slow["strategy"] == 3)


def test_scenario_files_read_back_to_the_cases_that_wrote_them(plant_geometry):
    for case in drive_cases(plant_geometry):
        folder = REFERENCES / case.folder
        assert (folder / "scenario.toml").read_text() == scenario_text(case)
        assert read_scenario(folder / "scenario.toml") == case


def test_every_file_says_what_wrote_it():
    for path in REFERENCES.rglob("*"):
        if path.suffix in (".opt", ".toml"):
            assert "srm-cosim reference --update" in path.read_text().splitlines()[0], path
        elif path.suffix == ".csv":
            assert path.read_text().startswith('"time",'), path  # plain CSV: fmpy reads no comments


# ---------------------------------------------------------------------------------- independent importers
# fmpy.simulate_fmu, libcosim and fmusim on every single-FMU case: tests/test_reference_importers.py


@pytest.mark.parametrize("case", CONTROLLER_CASES, ids=lambda c: c.name)
def test_the_controller_replayed_alone_equals_the_closed_loop_exactly(case, ours):
    """With Jacobi coupling the controller's inputs at t_k are the plant's outputs at t_k: fed
    them alone, it gives the loop's controller outputs bit for bit."""
    drive = case.drive()
    run = run_drive(drive.scenario, plant=ours["plant"], controller=ours["controller"], progress=False).result
    plant, loop = run.of("plant"), run.of("controller")
    inputs = {"time": plant["time"], **{n: plant[n] for n in ("i[1]", "i[2]", "i[3]", "theta", "omega")}}
    inputs["omega_ref"] = np.full_like(plant["time"], rpm_to_rad_per_s(drive.scenario.speed.initial()))
    inputs["T_ref_in"] = np.zeros_like(plant["time"])
    folder = REFERENCES / case.folder
    options = read_options(folder / "DPTCController_ref.opt")
    replay = run_single(ours["controller"], options, inputs, name="controller")
    assert list(replay) == list(loop)
    for name in loop:
        assert np.array_equal(replay[name], loop[name]), name
    shipped = read_trace(folder / "DPTCController_in.csv")
    assert np.array_equal(shipped["omega_ref"], inputs["omega_ref"])


# ---------------------------------------------------------------------------------- mutations
def first_failure(outcome) -> tuple[str, float]:
    failed = [s for r in outcome.reports for s in r.failed]
    assert failed, "the mutation was not caught"
    first = min(failed, key=lambda s: s.first_violation)
    line = outcome_line(outcome)
    assert first.name in line and f"t = {first.first_violation:.6g} s" in line, line
    return first.name, first.first_violation


@pytest.mark.parametrize("mode", ["strict", "tube"])
def test_plant_with_R_one_percent_high_is_caught_where_current_first_flows(mode, ours):
    case = case_named("SRMPlant/held_400rpm_carrier")
    R = start_value(ours["plant"], "R")
    outcome = check_case(case, roles_of(case, ours), mode, overrides={"plant": {"R": 1.01 * R}})
    name, when = first_failure(outcome)
    ref = read_trace(case.folder / "SRMPlant_ref.csv")
    # R*i acts from the first step a current flows in: the first row with a current is the first
    # point whose flux or current can differ
    carrying = np.any([ref[f"i[{p}]"] > 0 for p in (1, 2, 3)], axis=0)
    assert when == ref["time"][np.argmax(carrying)]
    assert name.startswith(("i[", "psi[", "T_", "E_", "P_cu", "W_field", "v_mean", "i_sq"))
    failed = {s.name for r in outcome.reports for s in r.failed}
    assert {"i[1]", "i[2]", "i[3]", "psi[1]", "psi[2]", "psi[3]", "E_cu"} <= failed
    assert "omega" not in failed and "theta" not in failed  # held speed: R cannot touch them


def test_plant_with_U_dc_one_percent_low_is_caught_at_the_first_step(ours):
    case = case_named("SRMPlant/held_200rpm_average")
    U_dc = start_value(ours["plant"], "U_dc")
    outcome = check_case(case, roles_of(case, ours), overrides={"plant": {"U_dc": 0.99 * U_dc}})
    name, when = first_failure(outcome)
    # the link voltage output u_dc shows it from the start; phase 3 starts inside its conduction
    # angle, so the first step already applies the low U_dc
    assert (name, when) == ("u_dc", 0.0)
    failed = {s.name: s for r in outcome.reports for s in r.failed}
    assert failed["v_mean[3]"].first_violation == pytest.approx(1e-4, abs=1e-15)


def test_a_duty_delayed_by_one_step_is_caught_one_step_after_its_first_change(ours, tmp_path):
    case = copy_case(case_named("SRMPlant/held_800rpm_carrier"), tmp_path)
    inputs = read_trace(case.folder / "SRMPlant_in.csv")
    duty = inputs["duty[1]"]
    inputs["duty[1]"] = np.concatenate([duty[:1], duty[:-1]])
    write_csv(case.folder / "SRMPlant_in.csv", inputs)
    outcome = check_case(case, roles_of(case, ours))
    name, when = first_failure(outcome)
    k = int(np.argmax(np.diff(duty) != 0)) + 1  # the first row whose duty differs from the row before
    assert when == pytest.approx(inputs["time"][k + 1], abs=1e-15)
    assert name in (
        "i[1]",
        "psi[1]",
        "v_mean[1]",
        "T_phase[1]",
        "T_e",
        "T_e_mean",
        "T_e_min",
        "T_e_max",
        "E_in",
        "i_sq_mean",
        "T_e_sq_mean",
        "P_cu",
        "E_cu",
        "W_field",
        "E_mech",
    )


def test_dptc_swapped_for_pwm_ditc_is_caught(ours):
    case = case_named("DPTCController/dptc_400rpm")
    outcome = check_case(case, roles_of(case, ours), overrides={"controller": {"method": 3}})
    name, when = first_failure(outcome)
    assert (name, when) == ("strategy", 0.0)  # the method in effect shows from the start
    failed = {s.name for r in outcome.reports for s in r.failed}
    assert {"duty[1]", "duty[2]", "duty[3]", "alloc_index"} <= failed
    # in the closed loop the plant's states show it one step after the first differing duty:
    # the duty output at t_k is applied over [t_k, t_k+1]
    loop = check_case(case_named("drive/dptc_400rpm"), ours, overrides={"controller": {"method": 3}})
    reports = {r.label.rsplit("/", 1)[-1]: r for r in loop.reports}
    duty = min(s.first_violation for s in reports["controller"].failed if s.name.startswith("duty["))
    plant = {s.name: s.first_violation for s in reports["plant"].failed}
    assert min(plant.values()) == pytest.approx(duty + 1e-4, abs=1e-12)
    assert {"i[1]", "i[2]", "i[3]", "theta", "omega"} <= set(plant)


def test_gauss_seidel_against_a_jacobi_reference_is_caught_at_the_first_step(ours):
    case = case_named("drive/dptc_400rpm")
    outcome = check_case(case, ours, coupling="gauss-seidel")
    name, when = first_failure(outcome)
    # the plant takes the duty computed at t_0 over [t_0, t_1] instead of duty_0: the states
    # differ at t_1 (and the controller, with its delay compensation off, from its first step)
    assert when == pytest.approx(1e-4, abs=1e-15)
    plant = next(r for r in outcome.reports if r.label.endswith("/plant"))
    assert not plant.passed


def test_the_tubes_separate_every_plant_bearing_case_from_R_one_percent_high(ours):
    R = start_value(ours["plant"], "R")
    for case in CASES:
        roles = roles_of(case, ours)
        if "plant" not in roles:
            continue
        outcome = check_case(case, roles, "tube", overrides={"plant": {"R": 1.01 * R}})
        failed = {s.name for r in outcome.reports for s in r.failed}
        assert {"i[1]", "i[2]", "i[3]"} <= failed, (case.name, failed)


# ---------------------------------------------------------------------------------- regeneration
def test_regenerated_references_equal_the_committed_ones_byte_for_byte(ours, tmp_path):
    written, unchanged, removed = update(tmp_path / "a", ours["plant"], ours["controller"])
    assert (written, unchanged, removed) == (len(list(REFERENCES.rglob("*.*"))), 0, 0)
    update(tmp_path / "b", ours["plant"], ours["controller"])
    for path in sorted(p for p in REFERENCES.rglob("*") if p.is_file()):
        relative = path.relative_to(REFERENCES)
        assert (tmp_path / "a" / relative).read_bytes() == path.read_bytes(), relative
        assert (tmp_path / "b" / relative).read_bytes() == path.read_bytes(), relative
    # a second update over the first writes nothing and removes files of cases that went away
    stale = tmp_path / "a" / "drive" / "gone" / "plant_ref.csv"
    stale.parent.mkdir()
    stale.write_text('"time"\n0.0\n')
    assert update(tmp_path / "a", ours["plant"], ours["controller"]) == (0, written, 1)
    assert not stale.parent.exists()


def test_reference_command_updates_and_lists(ours, tmp_path):
    proc = cli(
        "reference",
        "--update",
        "--output",
        str(tmp_path),
        "--plant",
        str(ours["plant"]),
        "--controller",
        str(ours["controller"]),
    )
    assert proc.returncode == 0, proc.stderr
    assert "98 file(s) written" in proc.stdout
    proc = cli("reference", "--output", str(tmp_path))
    assert proc.returncode == 0 and "drive/dptc_400rpm: controller_ref.csv" in proc.stdout


def test_each_fmu_ships_its_own_single_fmu_cases(ours):
    for role, model in (("plant", "SRMPlant"), ("controller", "DPTCController")):
        with zipfile.ZipFile(ours[role]) as archive:
            shipped = {n: archive.read(n) for n in archive.namelist() if n.startswith("documentation/references/")}
        expected = {
            f"documentation/references/{p.parent.name}/{p.name}": p.read_bytes()
            for p in (REFERENCES / model).glob("*/*")
        }
        assert shipped == expected


# ---------------------------------------------------------------------------------- the command
def test_verify_runs_every_case_and_exits_0(ours):
    proc = cli("verify", str(ours["plant"]), str(ours["controller"]))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert sum(line.startswith("PASS  ") for line in lines) == len(CASES)
    assert lines[-1].startswith(f"verify (strict): {len(CASES)} cases, {len(CASES)} pass")


def test_verify_with_only_the_plant_runs_its_cases_and_the_closed_loops(ours, tmp_path):
    outcomes = verify([ours["plant"]])
    names = {o.case.name for o in outcomes}
    assert not any(n.startswith("DPTCController/") for n in names)
    assert {"SRMPlant/held_400rpm_carrier", "drive/dptc_400rpm"} <= names
    assert all(o.passed for o in outcomes)


def test_an_fmu_takes_a_role_by_its_interface_whatever_its_model_name(ours, tmp_path):
    renamed = tmp_path / "SomeoneElsesMotor.fmu"
    with zipfile.ZipFile(ours["plant"]) as zin, zipfile.ZipFile(renamed, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'modelName="SRMPlant"', b'modelName="SomeoneElsesMotor"')
            zout.writestr(item, data)
    outcomes = verify([renamed], pattern="*400rpm*")
    roles = {o.case.name: o.fmus for o in outcomes}
    assert roles["SRMPlant/held_400rpm_carrier"] == {"plant": renamed}
    assert roles["drive/dptc_400rpm"] == {"plant": renamed, "controller": ours["controller"]}
    assert not any(name.startswith("DPTCController/") for name in roles)
    assert all(o.passed for o in outcomes)


def test_verify_fails_with_exit_1_naming_the_case_signal_and_time(ours, tmp_path):
    case = copy_case(case_named("SRMPlant/held_400rpm_average"), tmp_path)
    opt = case.folder / "SRMPlant_ref.opt"
    opt.write_text(opt.read_text() + "StartValue, R, 0.909\n")  # R +1 % in the run
    junit = tmp_path / "verify.xml"
    proc = cli("verify", str(ours["plant"]), "--references", str(tmp_path), "--junit", str(junit))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    line = next(line for line in proc.stdout.splitlines() if line.startswith("FAIL"))
    assert "SRMPlant/held_400rpm_average" in line and "out of tolerance from t = " in line
    assert "1 FAIL" in proc.stdout.splitlines()[-2]
    assert "<failure" in junit.read_text()


def not_an_fmu(tmp_path: Path) -> Path:
    path = tmp_path / "text.fmu"
    path.write_text("not a zip")
    return path


@pytest.mark.parametrize(
    "make_args, message",
    [
        (lambda tmp, ours, probe: [str(tmp / "missing.fmu")], "missing.fmu' does not exist"),
        (lambda tmp, ours, probe: [str(not_an_fmu(tmp))], "is not a readable FMU"),
        (lambda tmp, ours, probe: [str(probe)], "declares the interface of no shipped case"),
        (lambda tmp, ours, probe: ["--references", str(tmp / "nowhere")], "does not exist"),
        (lambda tmp, ours, probe: ["--references", str(tmp)], "holds no case"),
        (lambda tmp, ours, probe: ["--case", "nothing/like/this"], "holds no case matching"),
    ],
    ids=["missing FMU", "not an FMU", "no role", "no reference folder", "empty folder", "no case matches"],
)
def test_verify_exits_2_with_one_line_and_no_traceback(make_args, message, tmp_path, ours, probe_fmu):
    proc = cli("verify", *make_args(tmp_path, ours, probe_fmu))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr, proc.stderr
    assert proc.stderr.startswith("srm-cosim: ")


def test_verify_exits_2_when_our_fmus_are_not_built_or_a_reference_is_malformed(tmp_path):
    proc = cli("verify", env={"SRM_COSIM_FMU_DIR": str(tmp_path)})
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "does not exist" in proc.stderr and "make fmus" in proc.stderr
    case = copy_case(case_named("SRMPlant/held_400rpm_average"), tmp_path / "refs")
    (case.folder / "SRMPlant_ref.opt").write_text("Strict, i[*], wide, 1\n")
    proc = cli("verify", "--references", str(tmp_path / "refs"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "SRMPlant_ref.opt:1" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    proc = cli("verify", "--mode", "sideways")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "invalid choice" in proc.stderr


def test_reference_error_is_a_value_error():
    assert issubclass(ReferenceCaseError, ValueError)  # the command's handler maps it to exit 2


# ---------------------------------------------------------------------------------- other builds
def strip_binaries(src: Path, dst: Path) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item.filename))


@pytest.mark.slow
def test_a_clean_fmpy_compile_rebuild_of_each_fmu_passes_verify(ours, tmp_path):
    rebuilt = []
    for role in ("plant", "controller"):
        target = tmp_path / ours[role].name
        strip_binaries(ours[role], target)
        proc = subprocess.run(
            [sys.executable, "-m", "fmpy", "compile", str(target)],
            capture_output=True,
            text=True,
            timeout=600,
            cwd=tmp_path,
        )
        assert proc.returncode == 0, proc.stdout + proc.stderr
        rebuilt.append(target)
    proc = cli("verify", *map(str, rebuilt))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"{len(CASES)} pass" in proc.stdout.splitlines()[-1]


@pytest.mark.slow
def test_a_fused_multiply_add_build_passes_the_tubes(tmp_path):
    """-mfma -ffp-contract=fast rounds differently (as aarch64 does by default): the strict
    tolerances may reject it, the tubes must not."""
    root = Path(__file__).resolve().parents[1]
    for model in ("SRMPlant", "DPTCController"):
        subprocess.run(
            [
                sys.executable,
                str(root / "build_scripts" / "build_fmu.py"),
                model,
                "--extra-cflags=-mfma -ffp-contract=fast",
                "--out-dir",
                str(tmp_path),
                "--build-dir",
                str(tmp_path / "build"),
            ],
            check=True,
            capture_output=True,
            timeout=600,
        )
    fmus = [tmp_path / "SRMPlant.fmu", tmp_path / "DPTCController.fmu"]
    tube = verify(fmus, mode="tube")
    assert all(o.passed for o in tube), [outcome_line(o) for o in tube if not o.passed]
    strict = verify(fmus)
    print(f"FMA build: strict {sum(o.passed for o in strict)}/{len(strict)} cases pass, tube all")
