"""Where the project's FMUs are: the folder SRM_COSIM_FMU_DIR names (the sanitizer build, say),
else dist/ of the checkout this package runs from, else the FMUs installed with the package
(`make wheel` puts them in the wheel). The one place the harness, the tests and the benchmarks
look."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
PACKAGED_FMUS = PACKAGE / "fmus"  # filled by `make wheel`, not tracked by git
PACKAGED_KERNEL = PACKAGE / "native" / "libsrm_kernel.so"  # filled by `make wheel` too
ROOT = PACKAGE.parents[1]  # the checkout, when the package runs from one
TEST_FMU_DIR = ROOT / "build" / "test_fmus"
MODELS = ("SRMPlant", "DPTCController")


def in_checkout() -> bool:
    """Whether the package runs from a source checkout (an editable install) rather than a wheel."""
    return (ROOT / "pyproject.toml").is_file() and (ROOT / "fmu_src").is_dir()


def fmu_dir() -> Path:
    """SRM_COSIM_FMU_DIR (absolute, or relative to the checkout) when set; else dist/ of the
    checkout; else the FMUs installed with the package."""
    chosen = os.environ.get("SRM_COSIM_FMU_DIR")
    if chosen:
        folder = Path(chosen)
        return folder if folder.is_absolute() else ROOT / folder
    return ROOT / "dist" if in_checkout() else PACKAGED_FMUS


def fmu_path(model: str) -> Path:
    """The path of one of our FMUs (SRMPlant, DPTCController), whether it exists or not."""
    return fmu_dir() / f"{model}.fmu"


def test_fmu_path(model: str) -> Path:
    """A test FMU of tests/fmus/ (Probe, HysteresisController, AngleProbe), built into build/test_fmus/."""
    return TEST_FMU_DIR / f"{model}.fmu"


def kernel_path() -> Path:
    """The master's native stepping kernel (host-native, built by `make fmus`): the file
    SRM_COSIM_KERNEL names when set (absolute, or relative to the checkout); else the one in
    build/kernel/ of the checkout; else the one installed with the package. It may not exist:
    the master then steps in Python and says so (srm_cosim.cosim.kernel)."""
    chosen = os.environ.get("SRM_COSIM_KERNEL")
    if chosen:
        path = Path(chosen)
        return path if path.is_absolute() else ROOT / path
    return ROOT / "build" / "kernel" / "linux64" / "libsrm_kernel.so" if in_checkout() else PACKAGED_KERNEL
