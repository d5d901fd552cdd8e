"""Where the project's FMUs are: dist/ of the checkout, or the folder SRM_COSIM_FMU_DIR names
(the sanitizer build, say). The one place the harness, the tests and the benchmarks look."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TEST_FMU_DIR = ROOT / "build" / "test_fmus"


def fmu_dir() -> Path:
    """dist/ by default; SRM_COSIM_FMU_DIR (absolute, or relative to the checkout) when set."""
    folder = Path(os.environ.get("SRM_COSIM_FMU_DIR") or ROOT / "dist")
    return folder if folder.is_absolute() else ROOT / folder


def fmu_path(model: str) -> Path:
    """The path of one of our FMUs (SRMPlant, DPTCController), whether it exists or not."""
    return fmu_dir() / f"{model}.fmu"


def test_fmu_path(model: str) -> Path:
    """A test FMU of tests/fmus/ (Probe, HysteresisController, AngleProbe), built into build/test_fmus/."""
    return TEST_FMU_DIR / f"{model}.fmu"
