"""Building the C test drivers of tests/c/ and the FMU variants they load (ThreadSanitizer,
other machine data), with build_fmu.py's compile_program: the host layer (fmu_src/host/), the
compiler and the strict warnings of the FMUs."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from fmpy import read_model_description

from srm_cosim import locations
from srm_cosim.fmi.fmu import unpacked

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "build_scripts"))
import build_fmu  # noqa: E402

C_DIR = ROOT / "tests" / "c"
TSAN_DIR = ROOT / "build" / "tsan"
TSAN_FLAGS = ["-fsanitize=thread", "-g", "-O1"]
ALL_FMUS = ["SRMPlant", "DPTCController", "Probe", "HysteresisController", "AngleProbe"]


def fmu_file(model: str) -> Path:
    return locations.fmu_path(model) if model in locations.MODELS else locations.test_fmu_path(model)


def compile_driver(name: str, out: Path, flags: Sequence[str] = (), libs: Sequence[str] = ()) -> Path:
    """tests/c/<name>.c, a driver on the host layer, into `out`; flags after the project's, libs
    after -ldl -lm."""
    return build_fmu.compile_program([C_DIR / f"{name}.c"], out, flags=flags, libs=["-ldl", "-lm", *libs])


def tsan_fmu(model: str) -> Path:
    """build/tsan/<model>.fmu, built with ThreadSanitizer unless `make tsan` already did."""
    fmu = TSAN_DIR / f"{model}.fmu"
    if not fmu.is_file():
        build_fmu.build(model, TSAN_DIR, TSAN_DIR, False, TSAN_FLAGS)
    return fmu


def library_args(fmu: Path) -> tuple[list[str], dict[str, int]]:
    """[library, resources URI, GUID] of an FMU unpacked, and its value references by name."""
    folder = Path(unpacked(fmu))
    md = read_model_description(str(folder / "modelDescription.xml"))
    lib = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    refs = {v.name: v.valueReference for v in md.modelVariables}
    return [str(lib), (folder / "resources").as_uri(), md.guid], refs
