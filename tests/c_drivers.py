"""Building the C test drivers of tests/c/ and the FMU variants they load (ThreadSanitizer,
other machine data), with build_fmu.py's compiler and strict warnings."""

from __future__ import annotations

import subprocess
import sys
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


def compile_driver(name: str, out: Path, flags: list[str] = (), libs: list[str] = ()) -> Path:
    """tests/c/<name>.c (with fmu_src/bench/bench_dl.h and the FMI headers) into `out`."""
    out.parent.mkdir(parents=True, exist_ok=True)
    source = C_DIR / f"{name}.c"
    include = [C_DIR, ROOT / "fmu_src" / "bench", build_fmu.fmi_headers()]
    cmd = [*build_fmu.c_compiler(), *build_fmu.WARNINGS, "-D_POSIX_C_SOURCE=200809L", "-O1", *flags]
    cmd += [*(f"-I{d}" for d in include), str(source), "-o", str(out), "-ldl", "-lm", *libs]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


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
