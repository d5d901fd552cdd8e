"""Our FMUs in the importers users have: fmpy's validator, fmu_manipulation_toolbox's checker,
libcosim (OSP), and a rebuild from sources/ with `fmpy compile`. The validator and the checker
see the archives as shipped, with the binaries of every platform (tests/test_binaries.py reads
the binaries themselves)."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from importers import run_in_libcosim

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "build_scripts"))
import build_fmu  # noqa: E402

MODELS = ["SRMPlant", "DPTCController"]
# inputs that make each model do something while an importer steps it
EXERCISE = {"SRMPlant": ["speed_mode=1", "omega_set=41.9", "duty[1]=0.3", "duty[2]=-0.5"]}
# per model: parameters, and the inputs of step k (seeded), for the rebuild comparison
REBUILD_PARAMETERS = {
    "SRMPlant": {"speed_mode": 1, "omega_set": 41.9, "pwm_mode": 1},
    "DPTCController": {"control_mode": 1},
}
REBUILD_OUTPUTS = {
    "SRMPlant": ["i[1]", "i[2]", "i[3]", "T_e_mean", "E_in", "W_field"],
    "DPTCController": ["duty[1]", "duty[2]", "duty[3]", "T_ref_phase[1]", "T_ref_phase[2]", "T_est"],
}


def rebuild_inputs(model: str, k: int, rng) -> dict:
    if model == "SRMPlant":
        return dict(zip(["duty[1]", "duty[2]", "duty[3]"], rng.uniform(-1, 1, 3)))
    return {
        "i[1]": rng.uniform(0, 8),
        "i[2]": rng.uniform(0, 8),
        "i[3]": 0.0,
        "theta": 0.0042 * k,
        "omega": 41.9,
        "T_ref_in": rng.uniform(2, 8),
    }


@pytest.fixture(params=MODELS)
def model(request) -> str:
    return request.param


@pytest.fixture
def model_fmu(model, plant_fmu, controller_fmu) -> Path:
    """The model's FMU under test (dist/, or SRM_COSIM_FMU_DIR)."""
    return {"SRMPlant": plant_fmu, "DPTCController": controller_fmu}[model]


def shipped_platforms(fmu: Path) -> list[str]:
    """The FMU's platforms, after checking that it has one for each compiler present here
    (unless it is a single-platform build, such as the sanitizer's)."""
    platforms = build_fmu.platforms_of(fmu)
    if platforms != ["linux64"]:
        assert platforms == [p for p, t in build_fmu.TARGETS.items() if build_fmu.target_compiler(t)]
    return platforms


def test_fmpy_validation_reports_no_problem(model_fmu):
    from fmpy import supported_platforms
    from fmpy.validation import validate_fmu

    platforms = shipped_platforms(model_fmu)
    assert set(platforms) <= set(supported_platforms(str(model_fmu)))
    problems = validate_fmu(str(model_fmu))
    assert problems == []


def test_fmutool_check_reports_no_problem(model_fmu):
    shipped_platforms(model_fmu)
    fmutool = Path(sys.executable).parent / "fmutool"
    result = subprocess.run(
        [str(fmutool), "-input", str(model_fmu), "-check"], capture_output=True, text=True, timeout=120
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert "seems to be compliant with FMI-2.0" in output
    assert "No semantic error" in output
    assert "ERROR" not in output and "WARNING" not in output, output


def test_libcosim_loads_and_steps_with_no_error_logged(plant_fmu):
    # the controller's libcosim test is in test_controller_fmi.py
    report = run_in_libcosim(plant_fmu, 0.01, 1e-4, EXERCISE["SRMPlant"])
    # 10 ms at 30 % duty from standstill: the phase carries current and did work
    assert report["values"]["i[1]"] > 1.0 and report["values"]["E_in"] > 0.0


def strip_binaries(src: Path, dst: Path) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item.filename))


@pytest.mark.slow
def test_fmpy_compile_rebuilds_from_sources_with_the_same_outputs(model, model_fmu, open_fmu, tmp_path):
    rebuilt = tmp_path / f"{model}.fmu"
    strip_binaries(model_fmu, rebuilt)
    with zipfile.ZipFile(rebuilt) as z:
        assert not any(n.startswith("binaries/") for n in z.namelist())
    result = subprocess.run(
        [sys.executable, "-m", "fmpy", "compile", str(rebuilt)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    with zipfile.ZipFile(rebuilt) as z:
        assert f"binaries/linux64/{model}.so" in z.namelist()
    runs = []
    for path in (model_fmu, rebuilt):
        with open_fmu(path, REBUILD_PARAMETERS[model]) as fmu:
            rng = np.random.default_rng(7)
            rows = []
            for k in range(200):
                fmu.set(rebuild_inputs(model, k, rng))
                fmu.do_step(1e-4)
                rows.append(fmu.get_reals(REBUILD_OUTPUTS[model]))
        runs.append(np.array(rows))
    identical = np.array_equal(runs[0], runs[1])
    print(
        f"{model}: rebuilt binary gives {'bit-identical' if identical else 'different'} outputs, "
        f"largest difference {np.max(np.abs(runs[0] - runs[1])):.3e}"
    )
    np.testing.assert_allclose(runs[1], runs[0], rtol=1e-12, atol=1e-12)
