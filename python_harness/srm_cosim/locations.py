"""Where the project's FMUs are: the folder SRM_COSIM_FMU_DIR names (the sanitizer build, say),
else dist/ of the checkout this package runs from, else the FMUs installed with the package
(`make wheel` puts them in the wheel). The one place the harness, the tests and the benchmarks
look."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
PACKAGED_FMUS = PACKAGE / "fmus"  # filled by `make wheel`, not tracked by git
PACKAGED_KERNEL = PACKAGE / "native" / "libsrm_kernel.so"  # filled by `make wheel` too
PACKAGED_DRIVE_SHIM = PACKAGE / "native" / "drive_shim"  # <platform>/drive_shim.<ext>, by `make wheel` too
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


def fmu3_path(model: str) -> Path:
    """The FMI 3.0 Co-Simulation build of one of our FMUs (`make fmus`: dist/fmi3/), in the fmi3/
    folder of fmu_dir(), whether it exists or not."""
    return fmu_dir() / "fmi3" / f"{model}.fmu"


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


def drive_shim_dir() -> Path:
    """The folder of the drive FMU's shim (fmu_src/drive_shim/, built by `make fmus`), one
    <platform>/drive_shim.<ext> per platform built: the folder SRM_COSIM_DRIVE_SHIM names when set
    (absolute, or relative to the checkout: build/drive_shim/sanitize for the ASan+UBSan build);
    else build/drive_shim/ of the checkout; else the one installed with the package. It may lack
    a platform, or not exist: `srm-cosim export-fmu` then keeps the container's binary there and
    says so (srm_cosim.interop.drive_fmu_shim)."""
    chosen = os.environ.get("SRM_COSIM_DRIVE_SHIM")
    if chosen:
        path = Path(chosen)
        return path if path.is_absolute() else ROOT / path
    return ROOT / "build" / "drive_shim" if in_checkout() else PACKAGED_DRIVE_SHIM


CACHE_OFF = ("off", "0", "no", "none")  # values of SRM_COSIM_CACHE that turn the cache off
DEFAULT_CACHE_MB = 256


def cache_dir() -> Path | None:
    """Where extracted FMUs are kept between processes (srm_cosim.fmi.cache): SRM_COSIM_CACHE when
    set (None for 'off'); else $XDG_CACHE_HOME/srm-cosim, ~/.cache/srm-cosim when unset (Linux);
    ~/Library/Caches/srm-cosim (macOS); %LOCALAPPDATA%/srm-cosim/Cache (Windows)."""
    chosen = os.environ.get("SRM_COSIM_CACHE")
    if chosen:
        return None if chosen.strip().lower() in CACHE_OFF else Path(chosen).expanduser()
    if sys.platform.startswith("win"):
        base = os.environ.get("LOCALAPPDATA")
        return Path(base, "srm-cosim", "Cache") if base else Path.home() / "AppData" / "Local" / "srm-cosim" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "srm-cosim"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg if xdg and Path(xdg).is_absolute() else Path.home() / ".cache") / "srm-cosim"


def cache_limit_bytes() -> int:
    """The bound of that cache: SRM_COSIM_CACHE_MB megabytes (256 by default)."""
    text = os.environ.get("SRM_COSIM_CACHE_MB", "")
    try:
        megabytes = float(text) if text else DEFAULT_CACHE_MB
    except ValueError:
        megabytes = DEFAULT_CACHE_MB
    return int(max(megabytes, 0.0) * 1e6)
