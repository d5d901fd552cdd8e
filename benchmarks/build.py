"""What the benchmarks build for themselves: their C drivers (benchmarks/c/) and a test FMU that is
missing. The one path from benchmarks/ into build_scripts/: build_fmu.py compiles the drivers
(compile_program, with the host layer fmu_src/host/ and the FMUs' strict warnings) and the FMUs."""

from __future__ import annotations

import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
DRIVERS = Path(__file__).resolve().parent / "c"


def build_fmu() -> ModuleType:
    """build_scripts/build_fmu.py, imported."""
    folder = str(ROOT / "build_scripts")
    if folder not in sys.path:
        sys.path.insert(0, folder)
    import build_fmu as module

    return module


def compile_driver(name: str, out: Path, gen_dir: Path | None = None) -> Path:
    """benchmarks/c/<name>.c into the executable `out`.

    Parameters:
        name: the driver (plant_bench, controller_bench, drive_loop)
        out: the executable to write
        gen_dir: a model's generated folder, for a driver that takes value references from its
            model_vars.h (which needs fmu_src/common too); None for a driver that does not
    Returns:
        out
    """
    include = [gen_dir, ROOT / "fmu_src" / "common"] if gen_dir else []
    return build_fmu().compile_program([DRIVERS / f"{name}.c"], out, include=include)


def ensure_test_fmu(path: Path) -> Path:
    """A test FMU of build/test_fmus/ (`make bench` builds them first), built when it is missing."""
    if not path.exists():
        module = build_fmu()
        module.build(path.stem, path.parent, (ROOT / "build").resolve(), False)
    return path
