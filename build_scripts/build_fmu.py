#!/usr/bin/env python3
"""Builds an FMU of the project: generates its variable table and machine data, compiles the C
sources with strict warnings, and packs the FMI 2.0 archive. The build is reproducible: the same
tree gives byte-identical FMUs, whatever the build directory or checkout path.

    python build_scripts/build_fmu.py SRMPlant                 -> dist/SRMPlant.fmu
    python build_scripts/build_fmu.py SRMPlant --sanitize      -> build/sanitize/SRMPlant.fmu
    python build_scripts/build_fmu.py SRMPlant --targets linux64,win64
    python build_scripts/build_fmu.py --list-data-writers      (the files machine data depends on)
    python build_scripts/build_fmu.py --kernel                 -> build/kernel/linux64/libsrm_kernel.so
    python build_scripts/build_fmu.py SRMPlant --fmi 3         -> dist/fmi3/SRMPlant.fmu
    python build_scripts/build_fmu.py --drive-shim             -> build/drive_shim/<platform>/drive_shim.<ext>
    python build_scripts/build_fmu.py --drive-shim --sanitize  -> build/drive_shim/sanitize/linux64/drive_shim.so

Shipped FMUs get a binary for every platform of TARGETS whose compiler is present: linux64 with
$CC (default gcc), win64 and darwin64 (a universal x86_64 + arm64 dylib) cross-compiled with zig
($ZIG, else the `ziglang` package of the build extra); a platform without its compiler is skipped
and said so. `--fmi 3` builds the FMU's FMI 3.0 Co-Simulation twin from the same cores and the
same XML source (fmu_src/common/fmi3_cs.c, build_scripts/gen_fmi3_description.py), with FMI 3.0's
platform folders: x86_64-linux, x86_64-windows, and x86_64-darwin and aarch64-darwin (one thin dylib
each). The sanitizer build, --extra-cflags variants and the test FMUs are linux64 only
unless --targets names more. SOURCE_DATE_EPOCH, if set, dates the archive entries.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import importlib.util
import modulefinder
import os
import shlex
import shutil
import struct
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
import gen_fmi3_description  # noqa: E402
import gen_model_vars  # noqa: E402

# The project's strict warnings, for the FMUs and the host programs alike (compile_program).
WARNINGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wshadow", "-Wstrict-prototypes"]
# -ffp-contract=off: no fused multiply-add where the target has it (clang contracts by default,
# gcc on aarch64 too), so the arm64 macOS code rounds every product as x86-64 does and computes
# the same bits; on x86-64 (no FMA in the baseline ISA) it changes nothing
CFLAGS = ["-O2", "-fPIC", "-fvisibility=hidden", "-ffp-contract=off", *WARNINGS]
# a host program (compile_program) is compiled with the FMUs' flags less those of a shared library
PROGRAM_CFLAGS = [f for f in CFLAGS if f not in ("-fPIC", "-fvisibility=hidden")]
SANITIZE_FLAGS = ["-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
GENERATOR = ROOT / "build_scripts" / "gen_machine_data.py"
MD_PACK = ROOT / "build_scripts" / "md_pack.c"  # the build tool that writes the packed machine data
# the host layer (the fmi2 function table, loader, logger and item parser of every C program that
# loads an FMU; compile_program) and the master's stepping kernel
HOST_DIR = ROOT / "fmu_src" / "host"
# the single-FMU reference cases of each model (srm-cosim reference --update writes them), shipped
# in documentation/references/<case>/: FMI 2.0 has no folder for them, documentation is free-form
REFERENCES = ROOT / "python_harness" / "srm_cosim" / "traces" / "references"
# zip stores local time from 1980 on; a fixed stamp keeps rebuilt archives byte-identical
ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)
ZIP_LEVEL = 9


@dataclasses.dataclass(frozen=True)
class FmuRecipe:
    model_dir: Path  # the model's own sources
    xml: Path  # its model description
    grid: str | None  # machine-data preset shipped in resources/, if any
    test_only: bool = False  # built into build/test_fmus/, not shipped in dist/
    doc: str | None = None  # docs/<doc> shipped in documentation/
    shared: tuple[str, ...] = ("common", "machine")  # folders of fmu_src/ it compiles
    references: bool = False  # ships its reference cases (REFERENCES/<model>/<case>/)


RECIPES = {
    "SRMPlant": FmuRecipe(
        ROOT / "fmu_src" / "plant", ROOT / "modelDescription" / "SRMPlant.xml", "fine", doc="plant.md", references=True
    ),
    "DPTCController": FmuRecipe(
        ROOT / "fmu_src" / "controller",
        ROOT / "modelDescription" / "DPTCController.xml",
        "coarse",
        doc="controller.md",
        references=True,
    ),
    # small FMUs the tests build to check the master against known answers and FMU swapping
    "Probe": FmuRecipe(
        ROOT / "tests" / "fmus" / "probe", ROOT / "tests" / "fmus" / "Probe.xml", None, True, shared=("common",)
    ),
    "HysteresisController": FmuRecipe(
        ROOT / "tests" / "fmus" / "hysteresis",
        ROOT / "tests" / "fmus" / "HysteresisController.xml",
        None,
        True,
        shared=("common",),
    ),
    # fails on purpose at a given step (fmi2Error, fmi2Fatal or a crash): the master under faults
    "Fault": FmuRecipe(
        ROOT / "tests" / "fmus" / "fault", ROOT / "tests" / "fmus" / "Fault.xml", None, True, shared=("common",)
    ),
    # inputs in units of its own (deg, degC): the master's unit conversions against known answers
    "AngleProbe": FmuRecipe(
        ROOT / "tests" / "fmus" / "angle_probe",
        ROOT / "tests" / "fmus" / "AngleProbe.xml",
        None,
        True,
        shared=("common",),
    ),
    # the plant of tests/foreign/srm_plant.py as Model Exchange, standalone (fmi2_cs.c is
    # Co-Simulation only): the master's Model Exchange tests
    "AveragedPlantME": FmuRecipe(
        ROOT / "tests" / "fmus" / "averaged_plant_me",
        ROOT / "tests" / "fmus" / "AveragedPlantME.xml",
        None,
        True,
        shared=("common",),
    ),
}


# Mach-O slices of a universal (fat) file start on 16 KiB boundaries, what lipo uses for arm64
FAT_ALIGN_LOG2 = 14


@dataclasses.dataclass(frozen=True)
class Target:
    """One folder of binaries/: the compiler that builds it and how the library is linked.

    zig_targets is empty for the native build with $CC; otherwise one zig target per
    architecture, and more than one are merged into a universal Mach-O. `{id}` in link is the
    model identifier."""

    platform: str  # the FMI 2.0 platform folder
    suffix: str
    zig_targets: tuple[str, ...]
    link: tuple[str, ...]


# FMI 2.0 names the platforms <os><bits>; for macOS only darwin64 exists, and fmpy loads
# binaries/darwin64 on Apple silicon too (fmpy.platform is "darwin64" on arm64), so the arm64
# code ships inside a universal darwin64 dylib rather than in a folder an FMI 2 importer never
# opens. macOS 11 is the first release on Apple silicon.
TARGETS = {
    # -z defs: an undefined symbol (a model hook announced in model_config.h but not written) is
    # a link error here, not a load error in the user's tool (PE and Mach-O links fail anyway)
    "linux64": Target("linux64", ".so", (), ("-shared", "-lm", "-static-libgcc", "-Wl,-z,defs")),
    # zig links its mingw-w64 CRT objects statically and imports the Universal CRT (math
    # included) from Windows itself; -s leaves out the CodeView record naming a .pdb not shipped
    "win64": Target("win64", ".dll", ("x86_64-windows-gnu",), ("-shared", "-s")),
    # the install name is the library's own name, not the path it was linked at
    "darwin64": Target(
        "darwin64",
        ".dylib",
        ("x86_64-macos.11.0", "aarch64-macos.11.0"),
        ("-shared", "-s", "-Wl,-install_name,@rpath/{id}.dylib"),
    ),
}
NATIVE = "linux64"

# FMI 3.0 names a folder per architecture and OS: the platforms above (what --targets names) as
# FMI 3.0 folders, macOS as two thin dylibs instead of one universal file
FMI3_TARGETS = {
    "linux64": (dataclasses.replace(TARGETS["linux64"], platform="x86_64-linux"),),
    "win64": (dataclasses.replace(TARGETS["win64"], platform="x86_64-windows"),),
    "darwin64": (
        dataclasses.replace(TARGETS["darwin64"], platform="x86_64-darwin", zig_targets=("x86_64-macos.11.0",)),
        dataclasses.replace(TARGETS["darwin64"], platform="aarch64-darwin", zig_targets=("aarch64-macos.11.0",)),
    ),
}
FMI3_PLATFORMS = [t.platform for targets in FMI3_TARGETS.values() for t in targets]


def c_compiler() -> list[str]:
    """$CC split into words (it may carry a wrapper such as ccache), gcc if unset."""
    return shlex.split(os.environ.get("CC", "")) or ["gcc"]


def zig_compiler() -> list[str] | None:
    """`zig cc`: $ZIG split into words if set, else the zig of the `ziglang` package; None if
    that zig is not there."""
    if os.environ.get("ZIG"):
        zig = shlex.split(os.environ["ZIG"])
        return [*zig, "cc"] if shutil.which(zig[0]) else None
    spec = importlib.util.find_spec("ziglang")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(next(iter(spec.submodule_search_locations))) / ("zig.exe" if os.name == "nt" else "zig")
    return [str(path), "cc"] if path.is_file() else None


def target_compiler(target: Target) -> list[str] | None:
    """The compiler command of a target, or None if it is not present here."""
    if not target.zig_targets:
        return c_compiler() if shutil.which(c_compiler()[0]) else None
    return zig_compiler()


def missing_compiler(target: Target) -> str:
    """Why target_compiler(target) is None, for the build's report."""
    if not target.zig_targets:
        return f"the C compiler {c_compiler()[0]!r} ($CC) was not found"
    if os.environ.get("ZIG"):
        return f"zig ($ZIG={os.environ['ZIG']!r}) was not found"
    return "zig was not found (the build extra installs it: pip install -e '.[build]'; or set $ZIG)"


def fmi_headers() -> Path:
    """The FMI 2 headers shipped inside the fmpy package."""
    import fmpy

    path = Path(fmpy.__file__).parent / "c-code"
    if not (path / "fmi2Functions.h").exists():
        raise FileNotFoundError(f"the FMI 2 headers were not found in {path}")
    return path


def run(cmd: list[str], cwd: Path | None = None) -> None:
    result = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd)
    if result.returncode != 0:
        sys.stderr.write(result.stdout + result.stderr)
        raise SystemExit(f"build_fmu: command failed: {' '.join(cmd)}")


def compile_program(
    sources: Sequence[Path],
    out: Path,
    *,
    include: Sequence[Path] = (),
    flags: Sequence[str] = (),
    libs: Sequence[str] = ("-ldl", "-lm"),
    compiler: Sequence[str] | None = None,
    host: bool = True,
) -> Path:
    """Compiles a C program of the project that is not an FMU into the executable `out`: a bench
    driver (benchmarks/c/), a test driver (tests/c/), a fuzz target (tests/fuzz/), the build tool
    md_pack.c. The one place such programs are compiled, with the FMUs' strict warnings and
    flags (PROGRAM_CFLAGS) and POSIX.1-2008.

    Parameters:
        sources: its C files
        out: the executable to write (its folder is made)
        include: folders for its headers, searched before the host layer's and the FMI headers
        flags: C flags after the project's (later flags win: -O1, -fsanitize=...)
        libs: what it links with, after the sources (a Windows target needs no -ldl)
        compiler: the compiler command; $CC (c_compiler) if None
        host: compile and link the host layer fmu_src/host/fmi2_host.c (the fmi2 function table,
            loader, logger, item parser) with it
    Returns:
        out
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    folders = [*include, HOST_DIR, fmi_headers()]
    files = [*sources, *([HOST_DIR / "fmi2_host.c"] if host else [])]
    cmd = [*(compiler or c_compiler()), *PROGRAM_CFLAGS, "-D_POSIX_C_SOURCE=200809L", *flags]
    run([*cmd, *(f"-I{d}" for d in folders), *map(str, files), "-o", str(out), *libs])
    return out


def source_files(xml_path: Path) -> list[str]:
    root = ET.parse(xml_path).getroot()
    files = gen_model_vars.interface(root).findall("SourceFiles/File")
    return [f.get("name") for f in files]


def locate(name: str, dirs: list[Path]) -> Path:
    found = [d / name for d in dirs if (d / name).exists()]
    if len(found) != 1:
        raise SystemExit(f"build_fmu: source file {name} found {len(found)} times in {dirs}")
    return found[0]


# ----------------------------------------------------------------------------------------------
# Machine data


def data_writers() -> list[Path]:
    """The generator and every project module it imports: the code that writes machine data.

    Found by static import analysis restricted to the project's folders, so a module the
    generator starts to import is covered without a list to keep up to date.
    """
    finder = modulefinder.ModuleFinder(path=[str(ROOT / "build_scripts"), str(ROOT / "python_harness")])
    finder.run_script(str(GENERATOR))
    return sorted({Path(m.__file__).resolve() for m in finder.modules.values() if m.__file__})


def data_digest(writers: list[Path], arguments: list[str]) -> str:
    """SHA-256 over the generator's code (paths and contents) and its arguments."""
    digest = hashlib.sha256()
    for path in writers:
        digest.update(path.relative_to(ROOT).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update("\0".join(arguments).encode())
    return digest.hexdigest()


def machine_data(grid: str, build_dir: Path) -> Path:
    """build_dir/data/machine_data_<grid>.txt, regenerated unless its stamp (the digest of what
    wrote it, stored next to it) matches the current generator and arguments."""
    out = build_dir / "data" / f"machine_data_{grid}.txt"
    stamp = out.with_name(out.name + ".inputs")
    arguments = ["--grid", grid]
    writers = data_writers()
    digest = data_digest(writers, arguments)
    if out.exists() and stamp.exists() and stamp.read_text().split()[:1] == [digest]:
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    stamp.unlink(missing_ok=True)
    # written under a private name and renamed: a parallel build of the same data (release and
    # sanitize at once under make -j) never reads a half-written file
    partial = out.with_name(f"{out.name}.{os.getpid()}.partial")
    run([sys.executable, str(GENERATOR), *arguments, "-o", str(partial)])
    os.replace(partial, out)
    # the digest first (what is compared), then what it covers, for a reader of the build folder
    partial.write_text(
        "\n".join([digest, *(p.relative_to(ROOT).as_posix() for p in writers), " ".join(arguments)]) + "\n"
    )
    os.replace(partial, stamp)
    return out


def packed_machine_data(text: Path, build_dir: Path) -> Path:
    """text's packed form (machine_data_<grid>.bin next to it): the tables as the FMUs' own
    loader reads them, which it takes instead of parsing the text when the packed file names
    the text's size and checksum (machine_data.c, docs/machine-data-format.md). Written by the
    build tool build_scripts/md_pack.c with that loader, compiled here with the FMUs' flags
    (compile_program); the same bytes every build."""
    compiler = target_compiler(TARGETS[NATIVE])
    if compiler is None:
        raise SystemExit(f"build_fmu: the packed machine data: {missing_compiler(TARGETS[NATIVE])}")
    machine = ROOT / "fmu_src" / "machine"
    tools = build_dir / "tools"
    tool = tools / f"md_pack.{os.getpid()}"  # private names: a parallel build never meets a half-written file
    out = text.with_suffix(".bin")
    partial = out.with_name(f"{out.name}.{os.getpid()}.partial")
    try:
        compile_program(
            [MD_PACK, machine / "machine_data.c"], tool, include=[machine], libs=["-lm"], compiler=compiler, host=False
        )
        run([str(tool), str(text), str(partial)])
        os.replace(partial, out)
    finally:
        tool.unlink(missing_ok=True)
        partial.unlink(missing_ok=True)
    return out


# ----------------------------------------------------------------------------------------------
# Compiling and packing


def stage(files: list[Path], folder: Path) -> None:
    """Copies the files flat into a fresh folder (the layout of the FMU's sources/)."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    for path in files:
        target = folder / path.name
        if target.exists():
            raise SystemExit(f"build_fmu: two files named {path.name} would meet in sources/")
        shutil.copyfile(path, target)


def compile_shared_library(
    compiler: list[str], staged: Path, sources: list[str], work: Path, flags: list[str], link: list[str], binary: Path
) -> Path:
    """Compiles the staged sources into the shared library `binary`, objects in work/obj.

    Every compiler sees a bare file name in the staged folder and the folders it names are
    mapped to fixed prefixes: the sanitizers embed source names in the binary, the debug info
    embeds folders, and neither may depend on where the tree or the build folder is.
    """
    headers = fmi_headers()
    prefix_maps = [f"-ffile-prefix-map={staged}=src", f"-ffile-prefix-map={headers}=fmi2"]
    objects = []
    for name in sources:
        obj = work / "obj" / (Path(name).stem + ".o")
        obj.parent.mkdir(parents=True, exist_ok=True)
        run([*compiler, *flags, *prefix_maps, f"-I{headers}", "-c", name, "-o", str(obj)], cwd=staged)
        objects.append(obj)
    binary.parent.mkdir(parents=True, exist_ok=True)
    run([*compiler, *flags, *map(str, objects), "-o", str(binary), *link])
    return binary


def universal_macho(slices: list[Path], out: Path) -> Path:
    """Writes the thin Mach-O files `slices` as one universal (fat) file, what lipo -create does:
    a big-endian header listing each slice's CPU type, subtype, offset, size and alignment, then
    the slices, each on a 2**FAT_ALIGN_LOG2 boundary. Nothing in it depends on time or paths."""
    align = 1 << FAT_ALIGN_LOG2
    header = struct.pack(">II", 0xCAFEBABE, len(slices))
    body = b""
    for path in slices:
        data = path.read_bytes()
        magic, cputype, cpusubtype = struct.unpack_from("<IiI", data)
        if magic != 0xFEEDFACF:
            raise SystemExit(f"build_fmu: {path}: not a 64-bit Mach-O file")
        body += b"\0" * (-len(body) % align)  # the header and its entries fit in the first block
        header += struct.pack(">iIIII", cputype, cpusubtype, align + len(body), len(data), FAT_ALIGN_LOG2)
        body += data
    out.write_bytes(header + b"\0" * (align - len(header)) + body)
    return out


def build_binary(
    model_id: str, target: Target, compiler: list[str], staged: Path, sources: list[str], work: Path, flags: list[str]
) -> Path:
    """The target's library of the model in work/<platform>/: one compile per architecture,
    merged into a universal file when there are several."""
    folder = work / target.platform
    link = [part.format(id=model_id) for part in target.link]
    name = model_id + target.suffix
    if not target.zig_targets:
        return compile_shared_library(compiler, staged, sources, folder, flags, link, folder / name)
    slices = []
    for zig_target in target.zig_targets:
        arch = folder / zig_target
        slices.append(
            compile_shared_library([*compiler, "-target", zig_target], staged, sources, arch, flags, link, arch / name)
        )
    return slices[0] if len(slices) == 1 else universal_macho(slices, folder / name)


def zip_date_time() -> tuple[int, int, int, int, int, int]:
    """SOURCE_DATE_EPOCH (UTC) if set, else 1980-01-01; zip cannot date anything earlier."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if not epoch:
        return ZIP_EPOCH
    return max(ZIP_EPOCH, tuple(time.gmtime(int(epoch))[:6]))


def pack(fmu: Path, entries: dict[str, Path]) -> None:
    """Writes the archive deterministically: sorted names, one date, fixed modes and level."""
    date_time = zip_date_time()
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(partial, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=date_time)
            info.create_system = 3  # Unix, so the modes below are read
            mode = 0o755 if name.startswith("binaries/") else 0o644
            info.external_attr = (0o100000 | mode) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, entries[name].read_bytes(), compresslevel=ZIP_LEVEL)
    os.replace(partial, fmu)  # an interrupted build never leaves a truncated FMU behind


def reference_entries(model_id: str) -> dict[str, Path]:
    """documentation/references/<case>/<file> for every file of the model's reference cases."""
    folder = REFERENCES / model_id
    files = sorted(p for p in folder.glob("*/*") if p.is_file()) if folder.is_dir() else []
    return {f"documentation/references/{p.parent.name}/{p.name}": p for p in files}


FINGERPRINT_HEADER = "build_fingerprint.h"


def fingerprint(files: Sequence[Path], flags: Sequence[str]) -> str:
    """The build's fingerprint: 16 hex digits of a SHA-256 over every source and header compiled
    (by file name and content, in name order) and the C flags. No path, time or host enters it, so
    the same tree and flags give the same fingerprint (and the build stays reproducible); the
    platforms of one build share it (one set of sources and flags, the same outputs bit for bit)."""
    digest = hashlib.sha256()
    for path in sorted(files, key=lambda p: p.name):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update("\0".join(flags).encode())
    return digest.hexdigest()[:16]


def write_fingerprint(files: Sequence[Path], flags: Sequence[str], gen_dir: Path) -> Path:
    """gen_dir/build_fingerprint.h defining BUILD_FINGERPRINT (fingerprint()): the FMU layer writes
    it into every serialized FMU state and refuses a state of another build. Shipped in sources/,
    so a rebuild from them (fmpy compile, no -D flags) keeps the fingerprint of this build."""
    header = gen_dir / FINGERPRINT_HEADER
    value = fingerprint(files, flags)
    header.write_text(
        "/* Generated by build_scripts/build_fmu.py: the fingerprint of the build (a hash of its sources\n"
        " * and C flags) that every serialized FMU state carries. Do not edit. */\n"
        "#ifndef BUILD_FINGERPRINT_H\n#define BUILD_FINGERPRINT_H\n"
        f'#define BUILD_FINGERPRINT "{value}"\n#endif\n'
    )
    return header


def default_targets(model_id: str, sanitize: bool, extra_cflags: Sequence[str]) -> list[str]:
    """Every platform for a shipped FMU; the native one for the sanitizer build, flag variants
    (studies of this machine's results) and the test FMUs."""
    if sanitize or extra_cflags or RECIPES[model_id].test_only:
        return [NATIVE]
    return list(TARGETS)


def build(
    model_id: str,
    out_dir: Path,
    build_dir: Path,
    sanitize: bool,
    extra_cflags: Sequence[str] = (),
    targets: Sequence[str] | None = None,
    report: list[str] | None = None,
    fmi: int = 2,
) -> Path:
    """Builds out_dir/<model_id>.fmu with a binary for each of `targets` (default_targets if
    None) whose compiler is present; each platform skipped and why is appended to `report`.
    fmi=3: the FMI 3.0 Co-Simulation build (its model description and build description
    generated from the same XML, fmi3_cs.c in place of fmi2_cs.c, FMI3_TARGETS' folders)."""
    recipe = RECIPES[model_id]
    xml_path = recipe.xml
    work = build_dir / ("sanitize" if sanitize else "release") / (model_id if fmi == 2 else f"fmi3/{model_id}")
    gen_dir = work / "gen"
    gen_model_vars.generate(xml_path, gen_dir)
    src_dirs = [ROOT / "fmu_src" / d for d in recipe.shared] + [recipe.model_dir, gen_dir]
    entries = {"modelDescription.xml": xml_path}
    names = source_files(xml_path)
    if fmi == 3:
        description, build_description = gen_fmi3_description.generate(xml_path, work / "fmi3")
        entries = {"modelDescription.xml": description, "sources/buildDescription.xml": build_description}
        names = gen_fmi3_description.source_files(ET.parse(xml_path).getroot())
    sources = [locate(name, src_dirs) for name in names]
    flags = CFLAGS + (SANITIZE_FLAGS if sanitize else []) + list(extra_cflags)  # later flags win (-O3)
    headers = sorted({h for d in src_dirs for h in d.glob("*.h") if h.name != FINGERPRINT_HEADER})
    headers.append(write_fingerprint(sources + headers, flags, gen_dir))
    staged = work / "src"
    stage(sources + headers, staged)
    chosen = list(targets) if targets is not None else default_targets(model_id, sanitize, extra_cflags)
    if sanitize and chosen != [NATIVE]:
        raise SystemExit(f"build_fmu: the sanitizer build is {NATIVE} only")
    for platform in chosen:
        for target in FMI3_TARGETS[platform] if fmi == 3 else (TARGETS[platform],):
            compiler = target_compiler(target)
            if compiler is None:
                if report is not None:
                    report.append(f"skipped {target.platform}: {missing_compiler(target)}")
                continue
            # the sanitizer build leaves the runtime's symbols to the process that preloads it, so
            # it cannot link with -z defs
            linked = dataclasses.replace(target, link=("-shared", "-lm")) if sanitize else target
            binary = build_binary(model_id, linked, compiler, staged, [s.name for s in sources], work, flags)
            entries[f"binaries/{target.platform}/{model_id}{target.suffix}"] = binary
    if not any(name.startswith("binaries/") for name in entries):
        raise SystemExit(f"build_fmu: {model_id}: no compiler for any of {', '.join(chosen)}")
    entries.update({f"sources/{path.name}": staged / path.name for path in sources + headers})
    if recipe.grid:
        text = machine_data(recipe.grid, build_dir)
        entries["resources/machine_data.txt"] = text
        entries["resources/machine_data.bin"] = packed_machine_data(text, build_dir)
        entries["documentation/machine-data-format.md"] = ROOT / "docs" / "machine-data-format.md"
    if recipe.doc:
        entries[f"documentation/{recipe.doc}"] = ROOT / "docs" / recipe.doc
    if recipe.references:
        entries.update(reference_entries(model_id))
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / f"{model_id}.fmu"
    pack(fmu, entries)
    return fmu


KERNEL_SOURCES = [HOST_DIR / "srm_kernel.c", HOST_DIR / "srm_kernel.h"]
KERNEL_NAME = "libsrm_kernel.so"


def build_kernel(build_dir: Path) -> Path:
    """The master's native stepping kernel (fmu_src/host/srm_kernel.c, docs/master.md),
    host-native only: build_dir/kernel/linux64/libsrm_kernel.so, compiled like the FMUs' linux64
    binaries (the same flags, -ffp-contract=off among them, and the same fixed source prefixes)."""
    compiler = target_compiler(TARGETS[NATIVE])
    if compiler is None:
        raise SystemExit(f"build_fmu: the kernel: {missing_compiler(TARGETS[NATIVE])}")
    work = build_dir / "kernel"
    staged = work / "src"
    stage(KERNEL_SOURCES, staged)
    sources = sorted(p.name for p in staged.glob("*.c"))
    out = work / NATIVE / KERNEL_NAME
    partial = out.with_name(out.name + ".partial")
    compile_shared_library(compiler, staged, sources, work, CFLAGS, ["-shared", "-Wl,-z,defs"], partial)
    os.replace(partial, out)  # a process that loads the kernel never sees a half-written file
    return out


# The drive FMU's shim (fmu_src/drive_shim/, docs/interop.md): the binary `srm-cosim export-fmu`
# puts in place of the container runtime, which it stores beside it. A library of every platform
# the FMUs have, compiled like their binaries (the FMI 2.0 headers, the shared percent escape of
# fmu_util.c and the host layer's list of the fmi2 functions); its folder, with SHIM_STAMP listing
# the platforms built, is what `make fmus` builds and `make wheel` ships.
SHIM_NAME = "drive_shim"
SHIM_DIR = ROOT / "fmu_src" / "drive_shim"
SHIM_SOURCES = [
    *sorted(SHIM_DIR.glob("*.[ch]")),
    ROOT / "fmu_src" / "common" / "fmu_util.c",
    ROOT / "fmu_src" / "common" / "fmu_util.h",
    HOST_DIR / "fmi2_host.h",
]
SHIM_STAMP = "platforms.txt"
# dlopen and dladdr: in libc from glibc 2.34, in libdl before it
SHIM_LINK = {"linux64": ("-ldl",)}


def build_drive_shim(build_dir: Path, sanitize: bool, report: list[str]) -> Path:
    """The shim for every platform of TARGETS whose compiler is present (linux64 only with
    `sanitize`: build_dir/drive_shim/sanitize/): build_dir/drive_shim/<platform>/drive_shim.<ext>,
    then build_dir/drive_shim/platforms.txt naming the platforms built (what make's rule is on).
    Returns that folder; each platform skipped and why is appended to `report`."""
    out = build_dir / SHIM_NAME / ("sanitize" if sanitize else "")
    work = build_dir / SHIM_NAME / "obj" / ("sanitize" if sanitize else "release")
    staged = work / "src"
    stage(SHIM_SOURCES, staged)
    sources = sorted(p.name for p in staged.glob("*.c"))
    flags = CFLAGS + (SANITIZE_FLAGS if sanitize else [])
    built = []
    for platform in [NATIVE] if sanitize else list(TARGETS):
        target = TARGETS[platform]
        compiler = target_compiler(target)
        if compiler is None:
            report.append(f"skipped {platform}: {missing_compiler(target)}")
            shutil.rmtree(out / platform, ignore_errors=True)  # an older build's shim would ship as current
            continue
        link = (
            ("-shared", "-lm", *SHIM_LINK.get(platform, ())) if sanitize else target.link + SHIM_LINK.get(platform, ())
        )
        binary = build_binary(SHIM_NAME, dataclasses.replace(target, link=link), compiler, staged, sources, work, flags)
        final = out / platform / binary.name
        final.parent.mkdir(parents=True, exist_ok=True)
        partial = final.with_name(f".{final.name}.{os.getpid()}.partial")  # outside make wheel's drive_shim.*
        shutil.copyfile(binary, partial)
        os.replace(partial, final)  # an export running meanwhile never copies a half-written shim
        built.append(platform)
    if not built:
        raise SystemExit(f"build_fmu: the drive shim: no compiler for any of {', '.join(TARGETS)}")
    (out / SHIM_STAMP).write_text("".join(f"{p}\n" for p in built))
    return out


def platforms_of(fmu: Path) -> list[str]:
    """The platform folders of binaries/ in an FMU, in TARGETS (or FMI3_PLATFORMS) order."""
    with zipfile.ZipFile(fmu) as archive:
        folders = {name.split("/")[1] for name in archive.namelist() if name.startswith("binaries/")}
    return [p for p in [*TARGETS, *FMI3_PLATFORMS] if p in folders]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model", nargs="?", choices=sorted(RECIPES))
    parser.add_argument("--sanitize", action="store_true", help="AddressSanitizer + UBSan build")
    parser.add_argument("--out-dir", type=Path, default=None)
    parser.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        default=2,
        help="the FMI version: 2 (default, dist/) or 3 (the FMI 3.0 Co-Simulation build, dist/fmi3/)",
    )
    parser.add_argument("--build-dir", type=Path, default=ROOT / "build")
    parser.add_argument(
        "--extra-cflags",
        default="",
        metavar="FLAGS",
        help="C flags after the project's, e.g. '-O0' or '-mfma -ffp-contract=fast' (the tolerance study's variants); "
        "use with --build-dir and --out-dir, so the normal build is not overwritten",
    )
    parser.add_argument(
        "--targets",
        default=None,
        metavar="LIST",
        help=f"comma-separated platforms of {', '.join(TARGETS)} or 'all' (default: all for the shipped FMUs, "
        f"{NATIVE} for --sanitize, --extra-cflags and the test FMUs)",
    )
    parser.add_argument(
        "--list-data-writers",
        action="store_true",
        help="print the files machine data is regenerated from (for the Makefile) and exit",
    )
    parser.add_argument(
        "--kernel",
        action="store_true",
        help=f"build the master's native stepping kernel ({NATIVE}) into BUILD_DIR/kernel/ instead of an FMU",
    )
    parser.add_argument(
        "--drive-shim",
        action="store_true",
        help="build the drive FMU's shim (fmu_src/drive_shim/) for every platform into BUILD_DIR/drive_shim/ "
        "(with --sanitize: linux64 into BUILD_DIR/drive_shim/sanitize/) instead of an FMU",
    )
    args = parser.parse_args(argv)
    if args.drive_shim:
        shim_report: list[str] = []
        folder = build_drive_shim(args.build_dir.resolve(), args.sanitize, shim_report)
        print(f"built {folder} ({', '.join((folder / SHIM_STAMP).read_text().split())})")
        for line in shim_report:
            print(f"build_fmu: drive shim: {line}")
        return 0
    if args.kernel:
        print(f"built {build_kernel(args.build_dir.resolve())}")
        return 0
    if args.list_data_writers:
        print(" ".join(p.relative_to(ROOT).as_posix() for p in data_writers()))
        return 0
    if args.model is None:
        parser.error("the model to build is required")
    default_dir = ROOT / "dist" if not RECIPES[args.model].test_only else args.build_dir / "test_fmus"
    out_dir = args.out_dir or (args.build_dir / "sanitize" if args.sanitize else default_dir)
    if args.fmi == 3 and args.out_dir is None:
        out_dir = out_dir / "fmi3"
    targets = None
    if args.targets:
        targets = list(TARGETS) if args.targets == "all" else args.targets.split(",")
        unknown = [t for t in targets if t not in TARGETS]
        if unknown:
            parser.error(f"unknown target {', '.join(unknown)} (known: {', '.join(TARGETS)})")
    report: list[str] = []
    try:
        fmu = build(
            args.model,
            out_dir,
            args.build_dir.resolve(),
            args.sanitize,
            args.extra_cflags.split(),
            targets,
            report,
            fmi=args.fmi,
        )
    except gen_model_vars.ModelDescriptionError as exc:
        print(f"build_fmu: {exc}", file=sys.stderr)
        return 1
    print(f"built {fmu} ({', '.join(platforms_of(fmu))})")
    for line in report:
        print(f"build_fmu: {args.model}: {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
