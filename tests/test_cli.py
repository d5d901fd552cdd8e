"""The command line: `srm-cosim run` with its defaults, `info`, and clear errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from srm_cosim.machine.speed import rpm_to_rad_per_s

B = 0.005  # SRMPlant's default friction [N.m.s/rad]: the held speed's load torque rises by B*omega


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", *args], capture_output=True, text=True, timeout=600, cwd=cwd
    )


@pytest.fixture
def fmus(plant_fmu, controller_fmu) -> list[str]:
    """The FMUs under test (dist/ or SRM_COSIM_FMU_DIR) as options; everything else stays default."""
    return ["--plant", str(plant_fmu), "--controller", str(controller_fmu)]


def test_run_defaults_print_figures_and_write_traces_and_a_plot(tmp_path, fmus):
    # run from tmp_path: the FMUs are outside the working folder, so the header names them in full
    proc = cli("run", *fmus, "--output", str(tmp_path), "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    title, fmu_line = proc.stdout.splitlines()[:2]
    assert title == "DPTC; speed 400 rpm (speed loop); load 5 N.m; carrier PWM; jacobi coupling"
    assert fmu_line == f"  FMUs: plant SRMPlant ({fmus[1]}), controller DPTCController ({fmus[3]})"
    assert "K_pk" in proc.stdout and "not steady" not in proc.stdout
    T_avg = float(proc.stdout.split("T_avg ")[1].split()[0])
    assert abs(T_avg - (5.0 + B * rpm_to_rad_per_s(400))) < 0.05
    header = (tmp_path / "plant.csv").read_text().splitlines()[0]
    assert header.startswith('"time","i[1]","i[2]","i[3]"')
    assert (tmp_path / "controller.csv").exists() and (tmp_path / "drive.png").stat().st_size > 10_000


def test_set_overrides_a_parameter_and_bad_names_are_errors(tmp_path, fmus, controller_fmu):
    proc = cli("run", *fmus, "--output", str(tmp_path), "--quiet", "--stop-time", "0.05", "--set", "plant.nonsense=1")
    assert proc.returncode != 0
    assert "nonsense" in proc.stderr
    proc = cli(
        "run",
        "--output",
        str(tmp_path),
        "--quiet",
        "--plant",
        str(tmp_path / "missing.fmu"),
        "--controller",
        str(controller_fmu),
    )
    assert proc.returncode == 2 and "missing.fmu' does not exist" in proc.stderr
    proc = cli("run", "--method", "xyz")
    assert proc.returncode == 2 and "unknown method 'xyz'" in proc.stderr


def test_info_lists_variables_as_the_map_sees_them(plant_fmu):
    proc = cli("info", str(plant_fmu))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert any(l.split()[:4] == ["input", "duty[1]", "Real", "1"] for l in lines if l.strip())
    assert any(l.split()[:4] == ["output", "T_e_mean", "Real", "N.m"] for l in lines if l.strip())
