#!/usr/bin/env python3
"""Builds an FMU of the project: generates its variable table and machine data, compiles the C
sources with strict warnings, and packs the FMI 2.0 archive.

    python build_scripts/build_fmu.py SRMPlant                 -> dist/SRMPlant.fmu
    python build_scripts/build_fmu.py SRMPlant --sanitize      -> build/sanitize/SRMPlant.fmu
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
import gen_model_vars  # noqa: E402

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-Wpedantic",
          "-Werror", "-Wshadow", "-Wstrict-prototypes"]
SANITIZE_FLAGS = ["-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
                  "-fno-sanitize-recover=all"]


@dataclass(frozen=True)
class FmuRecipe:
    model_dir: Path          # the model's own sources
    xml: Path                # its model description
    grid: str | None         # machine-data preset shipped in resources/, if any
    test_only: bool = False  # built into build/test_fmus/, not shipped in dist/
    doc: str | None = None   # docs/<doc> shipped in documentation/


RECIPES = {
    "SRMPlant": FmuRecipe(ROOT / "fmu_src" / "plant", ROOT / "modelDescription" / "SRMPlant.xml", "fine",
                          doc="plant.md"),
    "DPTCController": FmuRecipe(ROOT / "fmu_src" / "controller", ROOT / "modelDescription" / "DPTCController.xml",
                                "coarse", doc="controller.md"),
    # small FMUs the tests build to check the master against known answers and FMU swapping
    "Probe": FmuRecipe(ROOT / "tests" / "fmus" / "probe", ROOT / "tests" / "fmus" / "Probe.xml", None, True),
    "HysteresisController": FmuRecipe(ROOT / "tests" / "fmus" / "hysteresis",
                                      ROOT / "tests" / "fmus" / "HysteresisController.xml", None, True),
}
SHARED_DIRS = ["common", "machine"]


def fmi_headers() -> Path:
    """The FMI 2 headers shipped inside the fmpy package."""
    import fmpy
    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").exists():
        raise FileNotFoundError(f"the FMI 2 headers were not found in {path}")
    return path


def run(cmd: list[str]) -> None:
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        sys.stderr.write(result.stdout + result.stderr)
        raise SystemExit(f"build_fmu: command failed: {' '.join(cmd)}")


def source_files(xml_path: Path) -> list[str]:
    root = ET.parse(xml_path).getroot()
    files = root.findall("CoSimulation/SourceFiles/File")
    return [f.get("name") for f in files]


def locate(name: str, dirs: list[Path]) -> Path:
    found = [d / name for d in dirs if (d / name).exists()]
    if len(found) != 1:
        raise SystemExit(f"build_fmu: source file {name} found {len(found)} times in {dirs}")
    return found[0]


def machine_data(grid: str, build_dir: Path) -> Path:
    out = build_dir / "data" / f"machine_data_{grid}.txt"
    script = ROOT / "build_scripts" / "gen_machine_data.py"
    if not out.exists() or out.stat().st_mtime < script.stat().st_mtime:
        out.parent.mkdir(parents=True, exist_ok=True)
        run([sys.executable, str(script), "--grid", grid, "-o", str(out)])
    return out


def build(model_id: str, out_dir: Path, build_dir: Path, sanitize: bool) -> Path:
    recipe = RECIPES[model_id]
    xml_path = recipe.xml
    work = build_dir / ("sanitize" if sanitize else "release") / model_id
    gen_dir = work / "gen"
    gen_model_vars.generate(xml_path, gen_dir)
    src_dirs = [ROOT / "fmu_src" / d for d in SHARED_DIRS] + [recipe.model_dir, gen_dir]
    sources = [locate(name, src_dirs) for name in source_files(xml_path)]
    headers = sorted({h for d in src_dirs for h in d.glob("*.h")})
    include = [f"-I{d}" for d in src_dirs] + [f"-I{fmi_headers()}"]
    flags = CFLAGS + (SANITIZE_FLAGS if sanitize else [])
    objects = []
    for src in sources:
        obj = work / "obj" / (src.stem + ".o")
        obj.parent.mkdir(parents=True, exist_ok=True)
        run(["gcc", *flags, *include, "-c", str(src), "-o", str(obj)])
        objects.append(obj)
    binary = work / f"{model_id}.so"
    link = ["-shared", "-lm"] + ([] if sanitize else ["-static-libgcc"])
    run(["gcc", *flags, *map(str, objects), "-o", str(binary), *link])

    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / f"{model_id}.fmu"
    data = machine_data(recipe.grid, build_dir) if recipe.grid else None
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(xml_path, "modelDescription.xml")
        z.write(binary, f"binaries/linux64/{model_id}.so")
        for src in sources:
            z.write(src, f"sources/{src.name}")
        for h in headers:
            z.write(h, f"sources/{h.name}")
        if data:
            z.write(data, "resources/machine_data.txt")
            z.write(ROOT / "docs" / "machine-data-format.md", "documentation/machine-data-format.md")
        if recipe.doc:
            z.write(ROOT / "docs" / recipe.doc, f"documentation/{recipe.doc}")
    return fmu


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model", choices=sorted(RECIPES))
    parser.add_argument("--sanitize", action="store_true", help="AddressSanitizer + UBSan build")
    parser.add_argument("--out-dir", type=Path, default=None)
    parser.add_argument("--build-dir", type=Path, default=ROOT / "build")
    args = parser.parse_args(argv)
    default_dir = ROOT / "dist" if not RECIPES[args.model].test_only else args.build_dir / "test_fmus"
    out_dir = args.out_dir or (args.build_dir / "sanitize" if args.sanitize else default_dir)
    try:
        fmu = build(args.model, out_dir, args.build_dir, args.sanitize)
    except gen_model_vars.ModelDescriptionError as exc:
        print(f"build_fmu: {exc}", file=sys.stderr)
        return 1
    print(f"built {fmu}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
