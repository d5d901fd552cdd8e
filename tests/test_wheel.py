"""The FMUs travel with the package: a wheel from `make wheel` carries both FMUs and the
reference cases, and installed in a fresh virtual environment outside the checkout it finds
them, runs the default scenario and verifies the FMUs against the shipped references."""

from __future__ import annotations

import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_a_wheel_installed_elsewhere_finds_runs_and_verifies_its_fmus(tmp_path):
    subprocess.run(["make", "--no-print-directory", "-C", str(ROOT), "wheel"], check=True, capture_output=True)
    wheel = max((ROOT / "dist").glob("srm_cosim-*.whl"), key=lambda p: p.stat().st_mtime)
    names = zipfile.ZipFile(wheel).namelist()
    assert {"srm_cosim/fmus/SRMPlant.fmu", "srm_cosim/fmus/DPTCController.fmu"} <= set(names)
    assert {"srm_cosim/fmus/fmi3/SRMPlant.fmu", "srm_cosim/fmus/fmi3/DPTCController.fmu"} <= set(names)  # FMI 3.0
    assert "srm_cosim/native/libsrm_kernel.so" in names  # the master's native stepping kernel
    assert sum(n.startswith("srm_cosim/traces/references/") for n in names) >= 90
    machines = {f"srm_cosim/machine/fea/fea_12_8{s}" for s in (".txt", "_coarse.txt", ".toml", "_fe.csv")}
    assert machines <= set(names)  # `--machine fea` (docs/machine-fea.md)
    subpackages = ("fmi", "cosim", "machine", "drive", "interop", "traces", "sweep", "paper", "report", "cli")
    assert {f"srm_cosim/{sub}/__init__.py" for sub in subpackages} <= set(names)
    assert not [n for n in names if n.startswith("benchmarks/") or "bench" in n.rsplit("/", 1)[-1]]  # dev tooling
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", str(wheel)], capture_output=True, text=True, timeout=900
    )
    assert install.returncode == 0, install.stderr
    command = env_dir / "bin" / "srm-cosim"
    elsewhere = tmp_path / "work"
    elsewhere.mkdir()
    found = subprocess.run(
        [str(command), "fmus", "--copy-to", "mine"], cwd=elsewhere, capture_output=True, text=True, timeout=300
    )
    assert found.returncode == 0, found.stderr
    assert "site-packages/srm_cosim/fmus/SRMPlant.fmu" in found.stdout
    assert (elsewhere / "mine" / "DPTCController.fmu").stat().st_size > 100_000
    fea = subprocess.run(
        [str(python), "-c", "from srm_cosim.machine.catalogue import resolve; print(resolve('fea').plant_data)"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
    )
    assert fea.returncode == 0 and "site-packages/srm_cosim/machine/fea/fea_12_8.txt" in fea.stdout, fea.stderr
    run = subprocess.run(
        # --kernel native: refused (exit 2) unless the installed package finds and loads its kernel
        [str(command), "run", "--stop-time", "0.2", "--no-plot", "--quiet", "--output", "out", "--kernel", "native"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    T_avg = float(run.stdout.split("T_avg ")[1].split()[0])
    assert T_avg == pytest.approx(5.209, abs=0.002)  # the default scenario's figure (docs/comparison.md)
    assert (elsewhere / "out" / "plant.csv").is_file()
    checked = subprocess.run([str(command), "verify"], cwd=elsewhere, capture_output=True, text=True, timeout=300)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert sys.executable not in str(command)  # really another interpreter environment
