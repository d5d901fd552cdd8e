"""Reference cases recorded from any map and scenario (`srm-cosim reference --record`, issue 20
item 4), run by `srm-cosim verify --references`: a case of a third-party plant (pythonfmu, wired
to DPTCController with a copy of the default map) passes on the FMUs it was recorded with and
fails, naming the signals, after a 1 % change of the plant's R (in the case's map, or in a plant
rebuilt with it); a missing FMU is one line and exit 2; --junit writes the report; a user's
scenario on our FMUs and a map with a third FMU are recorded and checked the same way."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import tomllib

from srm_cosim.cli import main
from srm_cosim.traces.compare import read_options, read_trace
from srm_cosim.traces.recorded import TUBE_SHARE, case_folder, fmu_digest
from srm_cosim.traces.store import ReferenceCaseError, find_cases

ROOT = Path(__file__).resolve().parents[1]
R_PLANT = 0.9  # the pythonfmu plant's R [ohm] (tests/foreign/srm_plant.py)
STOP = "0.02"  # s: three electrical periods at 400 rpm, every phase commutates


def cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _plant_with_R(folder: Path, R: float) -> Path:
    """The pythonfmu plant built from tests/foreign/srm_plant.py with another resistance."""
    from test_foreign_plant import SOURCE, _build

    text = SOURCE.read_text()
    assert f"self.U_dc, self.R, self.J, self.B = 300.0, {R_PLANT}, 0.01, 0.005" in text
    source = folder / "source.py"
    folder.mkdir(parents=True, exist_ok=True)
    source.write_text(text.replace(f"300.0, {R_PLANT}, 0.01", f"300.0, {R!r}, 0.01"))
    import test_foreign_plant

    original = test_foreign_plant.SOURCE
    test_foreign_plant.SOURCE = source
    try:
        return _build(folder / "build", {})
    finally:
        test_foreign_plant.SOURCE = original


@pytest.fixture(scope="module")
def foreign_plant(tmp_path_factory) -> Path:
    """The third-party plant (pythonfmu), skipped where pythonfmu cannot build or run it."""
    pytest.importorskip("pythonfmu", reason="pythonfmu (PyPI, the test extra) builds the third-party plant FMU")
    fmpy = pytest.importorskip("fmpy")
    from test_foreign_plant import _build

    plant = _build(tmp_path_factory.mktemp("foreign") / "plant", {})
    try:
        fmpy.simulate_fmu(str(plant), stop_time=2e-4, step_size=1e-4, output=["T_e"])
    except Exception as exc:  # noqa: BLE001 - whatever keeps the FMU from running here
        pytest.skip(f"the pythonfmu plant does not run in-process with fmpy here: {exc}")
    return plant


@pytest.fixture
def foreign_case(capsys, tmp_path, foreign_plant) -> tuple[Path, Path]:
    """A case recorded through the CLI from the foreign plant's map: (the references folder, the case)."""
    from test_foreign_plant import foreign_map

    repo = tmp_path / "repo"  # a user's repository: the FMU, the map and the committed cases
    (repo / "fmus").mkdir(parents=True)
    plant = repo / "fmus" / "LinearSRMPlant.fmu"
    plant.write_bytes(foreign_plant.read_bytes())
    cmap = foreign_map(repo, plant)
    refs = repo / "refs"
    code, out, err = cli(capsys, "reference", "--record", "foreign_400rpm", "--output", str(refs),
                         "--connections", str(cmap), "--stop-time", STOP)  # fmt: skip
    assert code == 0, err
    assert "recorded recorded/foreign_400rpm" in out
    return refs, refs / "recorded" / "foreign_400rpm"


def test_a_case_from_a_foreign_map_is_self_contained(foreign_case, foreign_plant):
    refs, case = foreign_case
    assert sorted(p.name for p in case.iterdir()) == [
        "controller_ref.csv", "controller_ref.opt", "map.toml", "plant_ref.csv", "plant_ref.opt", "scenario.toml",
    ]  # fmt: skip
    scenario = tomllib.loads((case / "scenario.toml").read_text())
    assert scenario["kind"] == "recorded" and scenario["stop_time"] == 0.02 and scenario["method"] == "dptc"
    assert scenario["fmus"]["plant"] == {"model": "LinearSRMPlant", "sha256": fmu_digest(foreign_plant)}
    assert scenario["fmus"]["controller"]["model"] == "DPTCController"
    cmap = tomllib.loads((case / "map.toml").read_text())
    # paths relative to the case folder: the repository moves as a whole
    assert cmap["fmus"]["plant"]["path"] == "../../../fmus/LinearSRMPlant.fmu"
    assert cmap["fmus"]["plant"]["parameters"] == {"speed_mode": 0}
    assert cmap["connections"]["controller.duty[1]"] == ["plant.duty[1]"]
    # every output of every FMU is a reference signal
    plant = read_trace(case / "plant_ref.csv")
    assert set(plant) == {"time", "i[1]", "i[2]", "i[3]", "theta", "omega", "T_e"}
    assert len(plant["time"]) == 201
    assert {"duty[1]", "T_ref", "omega_lim", "strategy"} <= set(read_trace(case / "controller_ref.csv"))
    # the default tolerances: strict last-bit noise; a tube of 1e-6 of each signal's peak, integers exact
    options = read_options(case / "plant_ref.opt")
    assert options.strict_for("i[1]") == (1e-12, 1e-12)
    peak = float(np.max(np.abs(plant["i[1]"])))
    dt, dy = options.tube_for("i[1]")
    assert dt == 0 and TUBE_SHARE * peak <= dy < 10 * TUBE_SHARE * peak
    assert read_options(case / "controller_ref.opt").tube_for("strategy") == (0.0, 0.0)
    assert [c.name for c in find_cases(refs)] == ["recorded/foreign_400rpm"]


def test_the_recorded_case_passes_verify_and_fails_after_R_plus_1_percent(capsys, foreign_case):
    refs, case = foreign_case
    for mode in ("strict", "tube"):
        code, out, err = cli(capsys, "verify", "--references", str(refs), "--mode", mode)
        assert code == 0, out + err
        assert re.search(
            r"PASS  recorded/foreign_400rpm  \(controller DPTCController.fmu, plant LinearSRMPlant.fmu; ", out
        )
        assert f"verify ({mode}): 1 cases, 1 pass, all pass" in out
    # R 1 % higher, in the case's map: the currents, the torque and the duties move
    map_file = case / "map.toml"
    text = map_file.read_text()
    assert 'parameters = { "speed_mode" = 0 }' in text
    map_file.write_text(
        text.replace(
            'parameters = { "speed_mode" = 0 }', f'parameters = {{ "speed_mode" = 0, "R" = {R_PLANT * 1.01!r} }}'
        )
    )
    for mode in ("strict", "tube"):
        code, out, err = cli(capsys, "verify", "--references", str(refs), "--mode", mode)
        assert code == 1, out + err
        line = next(line for line in out.splitlines() if line.startswith("FAIL  recorded/foreign_400rpm"))
        assert "out of tolerance from t = " in line and "more signal(s) fail: " in line, line
        for signal in ("i[1]", "T_e", "duty[1]"):
            assert signal in line, line
        assert f"verify ({mode}): 1 cases, 0 pass, 1 FAIL" in out


def test_a_rebuilt_plant_with_R_plus_1_percent_fails_and_is_named_as_another_file(capsys, tmp_path, foreign_case):
    refs, case = foreign_case
    plant = case.parents[2] / "fmus" / "LinearSRMPlant.fmu"
    plant.write_bytes(_plant_with_R(tmp_path / "rebuilt", R_PLANT * 1.01).read_bytes())
    # in a process of its own: pythonfmu imports an FMU's class by its module name, once a process
    done = subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "verify", "--references", str(refs)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    code, out = done.returncode, done.stdout
    assert code == 1, out + done.stderr
    assert "FAIL  recorded/foreign_400rpm" in out and "plant i[" in out
    assert "note: plant is not the file recorded (sha256 " in out


def test_a_missing_fmu_is_one_line_and_exit_2(capsys, foreign_case):
    refs, case = foreign_case
    plant = case.parents[2] / "fmus" / "LinearSRMPlant.fmu"
    plant.unlink()
    code, out, err = cli(capsys, "verify", "--references", str(refs))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("srm-cosim: recorded/foreign_400rpm: FMU plant '")
    assert str(plant) in err and "does not exist (recorded with sha256 " in err


def test_verify_writes_a_junit_report_of_the_recorded_case(capsys, tmp_path, foreign_case):
    refs, _ = foreign_case
    report = tmp_path / "verify.xml"
    code, out, err = cli(capsys, "verify", "--references", str(refs), "--junit", str(report))
    assert code == 0, out + err
    cases = ET.parse(report).getroot().iter("testcase")
    names = {(c.get("classname"), c.get("name")) for c in cases}
    assert ("recorded/foreign_400rpm/plant", "i[1]") in names
    assert ("recorded/foreign_400rpm/controller", "strategy") in names


def test_a_given_fmu_takes_the_place_of_the_recorded_one(capsys, foreign_case, plant_fmu):
    """`verify FMU --references DIR`: an FMU given on the command line that declares the
    interface of an FMU of the map runs in its place; ours (SRMPlant) is another model, so it fails."""
    refs, _ = foreign_case
    code, out, err = cli(capsys, "verify", str(plant_fmu), "--references", str(refs))
    assert code == 1, out + err
    assert "FAIL  recorded/foreign_400rpm  (controller DPTCController.fmu, plant SRMPlant.fmu;" in out
    assert "note: plant is not the file recorded" in out


def test_a_user_scenario_on_our_fmus(capsys, tmp_path):
    """Another speed profile, a --set and a family of the user's own; re-recording keeps the
    user's edited tolerances; a 1 % change of U_dc in the recorded scenario fails."""
    refs = tmp_path / "refs"
    args = ("reference", "--record", "ours/speed_steps", "--output", str(refs), "--speed", "0:300,0.01:350",
            "--load", "4", "--stop-time", STOP, "--set", "plant.U_dc=290")  # fmt: skip
    code, out, err = cli(capsys, *args)
    assert code == 0, err
    case = refs / "ours" / "speed_steps"
    scenario = tomllib.loads((case / "scenario.toml").read_text())
    assert scenario["speed"] == "0.0:300.0,0.01:350.0" and scenario["load"] == 4.0
    assert scenario["set"] == {"plant": {"U_dc": 290}}
    assert "T_e_mean" in read_trace(case / "plant_ref.csv")  # every output, the statistics too
    code, out, err = cli(capsys, "verify", "--references", str(refs), "--case", "ours/*")
    assert code == 0, out + err
    # the user's own tube survives a new recording
    opt = case / "plant_ref.opt"
    opt.write_text(opt.read_text().replace("Tube, i[1], 0.0, ", "Tube, i[1], 0.0, 0.5 #"))
    assert cli(capsys, *args)[0] == 0
    assert read_options(opt).tube_for("i[1]") == (0.0, 0.5)
    (case / "scenario.toml").write_text((case / "scenario.toml").read_text().replace('"U_dc" = 290', '"U_dc" = 292.9'))
    code, out, err = cli(capsys, "verify", "--references", str(refs))
    assert code == 1 and "FAIL  ours/speed_steps" in out, out + err


def test_a_map_with_a_third_fmu(capsys, tmp_path, probe_fmu):
    """A Probe beside plant and controller, fed the plant's speed: its outputs are references too."""
    default = (ROOT / "docs" / "examples" / "default_map.toml").read_text()
    text = default.replace("../../dist/", f"{ROOT / 'dist'}/").replace(
        '"plant.omega" = "controller.omega"', '"plant.omega" = ["controller.omega", "probe.u"]'
    )
    text = text.replace("[connections]", f'[fmus.probe]\npath = "{probe_fmu}"\n\n[connections]', 1)
    text = text.replace('order = ["controller", "plant"]', 'order = ["controller", "plant", "probe"]')
    cmap = tmp_path / "map.toml"
    cmap.write_text(text)
    refs = tmp_path / "refs"
    code, out, err = cli(capsys, "reference", "--record", "with_probe", "--output", str(refs),
                         "--connections", str(cmap), "--stop-time", "0.01")  # fmt: skip
    assert code == 0, err
    case = refs / "recorded" / "with_probe"
    probe = read_trace(case / "probe_ref.csv")
    plant = read_trace(case / "plant_ref.csv")
    assert np.array_equal(probe["y"][1:], plant["omega"][:-1])  # Jacobi: the speed of the step before
    code, out, err = cli(capsys, "verify", "--references", str(refs))
    assert (
        code == 0
        and "PASS  recorded/with_probe  (controller DPTCController.fmu, plant SRMPlant.fmu, probe Probe.fmu;" in out
    ), out + err


def test_bad_record_options_are_one_line(capsys, tmp_path):
    code, out, err = cli(capsys, "reference", "--record", "x")
    assert code == 2 and "--record x: give --output DIR" in err
    code, out, err = cli(capsys, "reference", "--record", "../x", "--output", str(tmp_path))
    assert code == 2 and "expected a case name" in err
    with pytest.raises(ReferenceCaseError):
        case_folder(tmp_path, "a/b/c")
    code, out, err = cli(
        capsys, "reference", "--record", "x", "--output", str(tmp_path), "--connections", str(tmp_path / "no.toml")
    )
    assert code == 2 and "does not exist" in err and err.count("\n") == 1


def test_a_case_recorded_from_an_ssp(capsys, tmp_path):
    """--ssp and --parameter-set as `srm-cosim run` takes them: the case names the archive (and
    its sha256), runs its FMUs with its start values, fails after a 1 % change of a --set value
    in the recorded scenario, and a missing archive is one line, exit 2."""
    ssp = tmp_path / "repo" / "drive.ssp"
    ssp.parent.mkdir()
    assert cli(capsys, "export-ssp", str(ssp))[0] == 0
    refs = tmp_path / "repo" / "refs"
    record = ("reference", "--record", "ssp_dptc_800rpm", "--output", str(refs), "--ssp", str(ssp))
    code, out, err = cli(
        capsys, *record, "--parameter-set", "dptc_800rpm", "--stop-time", "0.01", "--set", "plant.U_dc=300"
    )
    assert code == 0, err
    case = refs / "recorded" / "ssp_dptc_800rpm"
    scenario = tomllib.loads((case / "scenario.toml").read_text())
    assert scenario["ssp"] == "../../../drive.ssp" and scenario["parameter_set"] == "dptc_800rpm"
    assert scenario["ssp_sha256"] == fmu_digest(ssp) and not (case / "map.toml").exists()
    assert scenario["speed"] == 800.0  # what the parameter set describes
    code, out, err = cli(capsys, "verify", "--references", str(refs))
    assert code == 0 and "PASS  recorded/ssp_dptc_800rpm" in out, out + err
    text = (case / "scenario.toml").read_text()
    (case / "scenario.toml").write_text(text.replace('"U_dc" = 300', '"U_dc" = 303.0'))
    code, out, err = cli(capsys, "verify", "--references", str(refs))
    assert code == 1 and "FAIL  recorded/ssp_dptc_800rpm" in out, out + err
    ssp.unlink()
    code, out, err = cli(capsys, "verify", "--references", str(refs))
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"srm-cosim: recorded/ssp_dptc_800rpm: SSP '{ssp}' does not exist")
    code, out, err = cli(capsys, "reference", "--record", "x", "--output", str(refs), "--ssp", str(ssp), "--speed", "3")
    assert code == 2 and "--speed cannot be given with --ssp" in err
