"""SRMPlant's memory under valgrind memcheck, through the C bench driver benchmarks/c/plant_bench.c
(no Python in the process): no leak and no invalid access over a run, and none when instantiation fails."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from srm_cosim.fmi.fmu import unpacked

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")


@pytest.fixture(scope="module")
def driver(tmp_path_factory) -> Path:
    from benchmarks.build import compile_driver

    out = tmp_path_factory.mktemp("bench") / "plant_bench"
    return compile_driver("plant_bench", out, ROOT / "build" / "release" / "SRMPlant" / "gen")


def memcheck(driver: Path, unzipdir: Path, steps: int) -> subprocess.CompletedProcess:
    library = unzipdir / "binaries" / "linux64" / "SRMPlant.so"
    return subprocess.run(
        [
            "valgrind",
            "--leak-check=full",
            "--errors-for-leak-kinds=definite,indirect",
            "--error-exitcode=99",
            str(driver),
            str(library),
            (unzipdir / "resources").as_uri(),
            str(steps),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_a_run_leaks_nothing_and_touches_no_invalid_memory(driver, plant_fmu):
    proc = memcheck(driver, Path(unpacked(plant_fmu)), 300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in proc.stderr
    assert "definitely lost: 0 bytes" in proc.stderr or "no leaks are possible" in proc.stderr


def test_a_failed_instantiation_frees_everything(driver, plant_fmu, tmp_path):
    from importers import copy_unpacked
    from md_corruptions import corruptions

    copy = copy_unpacked(plant_fmu, tmp_path / "fmu")
    data = copy / "resources" / "machine_data.txt"
    label, text, line = corruptions(data.read_text())[3]
    data.write_text(text)
    proc = memcheck(driver, copy, 10)
    assert proc.returncode == 3, proc.stderr[-3000:]  # the driver's "instantiation failed"
    assert f"machine_data.txt:{line}:" in proc.stderr  # the FMU said why, with the line
    assert "ERROR SUMMARY: 0 errors" in proc.stderr
