"""The shipped binaries of each FMU, read with LIEF (ELF, PE and Mach-O alike): every platform
whose compiler is present is there, each exports the FMI 2.0 Co-Simulation functions and
nothing else but what its linker adds, is built for the right machine and needs nothing a user's
system lacks. The win64 DLLs run under wine, where it is installed, and must reproduce the
linux64 binaries' outputs."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import zipfile
from pathlib import Path
from urllib.parse import quote

import numpy as np
import pytest

from srm_cosim.fmi.fmu import unpacked

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "build_scripts"))
import build_fmu  # noqa: E402

lief = pytest.importorskip("lief")
lief.logging.disable()

MODELS = ["SRMPlant", "DPTCController"]
PLATFORMS = list(build_fmu.TARGETS)
# FMI 2.0 section 2.1 and 4.2: the common functions and the Co-Simulation ones
FMI2_CS_FUNCTIONS = frozenset(
    "fmi2" + name
    for name in (
        "GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment "
        "EnterInitializationMode ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean "
        "GetString SetReal SetInteger SetBoolean SetString GetFMUstate SetFMUstate FreeFMUstate "
        "SerializedFMUstateSize SerializeFMUstate DeSerializeFMUstate GetDirectionalDerivative "
        "SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep GetStatus GetRealStatus "
        "GetIntegerStatus GetBooleanStatus GetStringStatus"
    ).split()
)
# what the linker exports from every library of a platform whatever the sources say (C names:
# Mach-O's leading underscore removed): zig's Mach-O linker exports the image's header and
# __dso_handle, and ignores -exported_symbols_list
TOOLCHAIN_EXPORTS = {
    "linux64": frozenset(),
    "win64": frozenset(),
    "darwin64": frozenset({"_mh_dylib_header", "__dso_handle"}),
}
# the libraries a binary may load: the C library of the system, which every user has
SYSTEM_LIBRARIES = {
    "linux64": lambda name: name in {"libc.so.6", "libm.so.6"},
    "win64": lambda name: name.upper() == "KERNEL32.DLL" or name.lower().startswith("api-ms-win-crt-"),
    "darwin64": lambda name: name == "/usr/lib/libSystem.B.dylib",
}


@pytest.fixture(params=MODELS)
def model(request) -> str:
    return request.param


@pytest.fixture
def model_fmu(model, plant_fmu, controller_fmu) -> Path:
    return {"SRMPlant": plant_fmu, "DPTCController": controller_fmu}[model]


def binary(fmu: Path, model: str, platform: str) -> bytes:
    name = f"binaries/{platform}/{model}{build_fmu.TARGETS[platform].suffix}"
    with zipfile.ZipFile(fmu) as archive:
        if name not in archive.namelist():
            pytest.skip(f"{fmu.name} has no {name} (its compiler was missing at build time)")
        return archive.read(name)


def test_every_platform_with_a_compiler_here_is_shipped(model, model_fmu):
    from fmpy import supported_platforms

    present = [p for p in PLATFORMS if build_fmu.target_compiler(build_fmu.TARGETS[p]) is not None]
    assert build_fmu.platforms_of(model_fmu) == present
    assert set(supported_platforms(str(model_fmu))) == {"c-code", *present}


def exports_and_libraries(data: bytes, platform: str, model: str) -> list[tuple[str, set[str], list[str]]]:
    """(architecture, exported C names, libraries loaded) of each architecture in the binary,
    after checking its format, file type and machine."""
    if platform == "linux64":
        elf = lief.ELF.parse(list(data))
        assert elf.header.identity_class == lief.ELF.Header.CLASS.ELF64
        assert elf.header.file_type == lief.ELF.Header.FILE_TYPE.DYN
        assert elf.header.machine_type == lief.ELF.ARCH.X86_64
        return [("x86_64", {s.name for s in elf.exported_symbols}, list(elf.libraries))]
    if platform == "win64":
        pe = lief.PE.parse(list(data))
        assert pe.header.machine == lief.PE.Header.MACHINE_TYPES.AMD64
        assert pe.optional_header.magic == lief.PE.PE_TYPE.PE32_PLUS
        assert pe.header.has_characteristic(lief.PE.Header.CHARACTERISTICS.DLL)
        assert pe.get_export().name == f"{model}.dll"
        # no CodeView record naming a .pdb of the build machine: reproducible, nothing to find
        assert lief.PE.Debug.TYPES.CODEVIEW not in {d.type for d in pe.debug}
        return [("x86_64", {e.name for e in pe.get_export().entries}, [lib.name for lib in pe.imports])]
    fat = lief.MachO.parse(list(data))
    assert fat is not None and fat.size == 2, "darwin64 is a universal binary of x86_64 and arm64"
    slices = []
    for macho in fat:
        arch = {lief.MachO.Header.CPU_TYPE.X86_64: "x86_64", lief.MachO.Header.CPU_TYPE.ARM64: "arm64"}[
            macho.header.cpu_type
        ]
        assert macho.header.file_type == lief.MachO.Header.FILE_TYPE.DYLIB
        ids = [lib.name for lib in macho.libraries if lib.command == lief.MachO.LoadCommand.TYPE.ID_DYLIB]
        assert ids == [f"@rpath/{model}.dylib"]  # its install name, not the path it was linked at
        assert list(macho.build_version.minos) == [11, 0, 0]
        if arch == "arm64":  # Apple silicon loads signed code only (an ad-hoc signature will do)
            assert macho.has_code_signature
        names = {s.name[1:] for s in macho.exported_symbols if s.name.startswith("_")}
        assert len(names) == len(list(macho.exported_symbols))
        libraries = [lib.name for lib in macho.libraries if lib.command != lief.MachO.LoadCommand.TYPE.ID_DYLIB]
        slices.append((arch, names, libraries))
    assert sorted(arch for arch, _, _ in slices) == ["arm64", "x86_64"]
    return slices


@pytest.mark.parametrize("platform", PLATFORMS)
def test_binary_exports_the_fmi2_cs_functions_and_nothing_else(model, model_fmu, platform):
    for arch, names, libraries in exports_and_libraries(binary(model_fmu, model, platform), platform, model):
        missing = FMI2_CS_FUNCTIONS - names
        extra = names - FMI2_CS_FUNCTIONS - TOOLCHAIN_EXPORTS[platform]
        print(
            f"{model} {platform}/{arch}: {len(names & FMI2_CS_FUNCTIONS)} fmi2 functions, toolchain adds "
            f"{sorted(names & TOOLCHAIN_EXPORTS[platform])}, loads {libraries}"
        )
        assert not missing, f"{platform}/{arch} does not export {sorted(missing)}"
        assert not extra, f"{platform}/{arch} also exports {sorted(extra)}"
        assert all(SYSTEM_LIBRARIES[platform](name) for name in libraries), libraries


def test_arm64_code_has_no_fused_multiply_add(model, model_fmu):
    # clang contracts a*b + c into one FMADD by default; built with -ffp-contract=off, the arm64
    # slice rounds every product as x86-64 does. A64 encodes its floating-point 3-source
    # instructions (FMADD, FMSUB, FNMADD, FNMSUB) with 0x1F in the top byte, and __text holds
    # only instructions (constants live in other sections)
    fat = lief.MachO.parse(list(binary(model_fmu, model, "darwin64")))
    (arm64,) = [m for m in fat if m.header.cpu_type == lief.MachO.Header.CPU_TYPE.ARM64]
    code = bytes(arm64.get_section("__text").content)
    words = struct.unpack(f"<{len(code) // 4}I", code)
    assert len(words) > 1000
    assert [hex(w) for w in words if w >> 24 == 0x1F] == []


# ----------------------------------------------------------------------------------------------
# The win64 DLLs, run


# per model: what fmu_steps sets in initialization mode and the Real outputs it prints each step
RUNS = {
    "SRMPlant": (
        {"speed_mode": 1, "omega_set": 41.9, "duty[1]": 0.3, "duty[2]": -0.5},
        ["i[1]", "i[2]", "psi[1]", "T_e_mean", "theta", "E_in", "W_field"],
    ),
    "DPTCController": (
        {"control_mode": 0, "omega_ref": 41.9, "omega": 41.0, "i[1]": 3.0, "i[2]": 0.5, "theta": 0.1},
        ["duty[1]", "duty[2]", "duty[3]", "T_ref", "T_ref_phase[1]", "T_est"],
    ),
}
STEPS = 100


def wine() -> str | None:
    return shutil.which("wine") or shutil.which("wine64")


@pytest.fixture(scope="module")
def drivers(tmp_path_factory) -> dict[str, list[str]]:
    """fmu_steps built for this machine with $CC and for Windows with zig, as commands."""
    zig = build_fmu.zig_compiler()
    if zig is None:
        pytest.skip(f"no win64 binaries to run: {build_fmu.missing_compiler(build_fmu.TARGETS['win64'])}")
    runner = wine()
    if runner is None:
        pytest.skip("wine is not installed (apt-get install wine64): the win64 DLLs are checked above, not run")
    out = tmp_path_factory.mktemp("fmu_steps")
    source = [ROOT / "tests" / "c" / "fmu_steps.c"]
    native = build_fmu.compile_program(source, out / "fmu_steps", libs=["-ldl"])
    windows = [*zig, "-target", "x86_64-windows-gnu"]
    exe = build_fmu.compile_program(source, out / "fmu_steps.exe", flags=["-s"], libs=[], compiler=windows)
    return {"linux64": [str(native)], "win64": [runner, str(exe)]}


def windows_path(path: Path) -> str:
    """The path under wine's default drive Z:, which maps the root of the Unix file system."""
    return "Z:" + str(path.resolve()).replace("/", "\\")


def run_steps(command: list[str], platform: str, fmu: Path, model: str, wineprefix: Path) -> np.ndarray:
    from fmpy import read_model_description

    description = read_model_description(str(fmu))
    variables = {v.name: v for v in description.modelVariables}
    settings, outputs = RUNS[model]
    arguments = [
        f"{'r' if variables[name].type == 'Real' else 'i'}{variables[name].valueReference}={value!r}"
        for name, value in settings.items()
    ] + [f"o{variables[name].valueReference}" for name in outputs]
    unzipdir = Path(unpacked(fmu, platform))
    library = unzipdir / "binaries" / platform / f"{model}{build_fmu.TARGETS[platform].suffix}"
    if platform == "win64":  # a drive letter in the URI, as fmpy on Windows passes file:///C:/...
        location, resources = windows_path(library), "file:///Z:" + quote(str((unzipdir / "resources").resolve()))
    else:
        location, resources = str(library), (unzipdir / "resources").as_uri()
    env = {**os.environ, "WINEPREFIX": str(wineprefix), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}
    result = subprocess.run(
        [*command, location, resources, description.guid, str(STEPS), "1e-4", *arguments],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    rows = np.array([[float(x) for x in line.split()] for line in result.stdout.splitlines()])
    assert rows.shape == (STEPS, 1 + len(outputs))
    return rows


@pytest.mark.slow
def test_win64_dll_under_wine_reproduces_the_linux64_outputs(model, model_fmu, drivers, tmp_path_factory):
    binary(model_fmu, model, "win64")  # skips if the FMU has none
    prefix = tmp_path_factory.getbasetemp() / "wineprefix"
    linux = run_steps(drivers["linux64"], "linux64", model_fmu, model, prefix)
    windows = run_steps(drivers["win64"], "win64", model_fmu, model, prefix)
    np.testing.assert_array_equal(windows[:, 0], np.arange(1, STEPS + 1) * 1e-4)
    outputs = linux[:, 1:]
    assert np.ptp(outputs, axis=0).max() > 0.0, "the run did nothing to compare"
    difference = np.abs(windows[:, 1:] - outputs)
    identical = int(np.sum(windows[:, 1:] == outputs))
    print(
        f"{model}: win64 under wine vs linux64, {STEPS} steps x {outputs.shape[1]} outputs: "
        f"{identical}/{outputs.size} values bit-identical, largest difference {difference.max():.3e}"
    )
    np.testing.assert_allclose(windows[:, 1:], outputs, rtol=1e-12, atol=1e-12)
