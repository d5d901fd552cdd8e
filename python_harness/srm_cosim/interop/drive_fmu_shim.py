"""The drive FMU's binaries: fmu_manipulation_toolbox 2.0's container runtime logs "Solver
configure...." at error level on every fmi2Instantiate, so the export stores it beside our shim
(fmu_src/drive_shim/) under <identifier>_container.<ext> and puts the shim in its place; the shim
forwards every call and every other message (docs/interop.md)."""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from pathlib import Path

from srm_cosim.locations import drive_shim_dir

SHIM_NAME = "drive_shim"  # its file in each platform folder of drive_shim_dir() (build_fmu.py --drive-shim)
# the name the shim opens beside itself: its own with this before the extension (shim_runtime.h)
RUNTIME_SUFFIX = "_container"
SUFFIXES = {"linux64": ".so", "win64": ".dll", "darwin64": ".dylib"}  # the FMI 2.0 platforms the container has


def runtime_entry(identifier: str, platform: str) -> str:
    """The archive name of the container runtime once the shim is in place."""
    return f"binaries/{platform}/{identifier}{RUNTIME_SUFFIX}{SUFFIXES[platform]}"


def install_shim(
    fmu: Path, identifier: str, shim_dir: Path | None = None, say: Callable[[str], None] | None = None
) -> list[str]:
    """Rewrites the container FMU `fmu` in place: for every platform whose binary
    binaries/<platform>/<identifier>.<ext> it has, the binary moves to
    binaries/<platform>/<identifier>_container.<ext> and shim_dir/<platform>/drive_shim.<ext> (by
    default in drive_shim_dir()) takes its name. A platform without a shim keeps the container's
    binary as it is, and `say` is told so. The entries keep their order and the shim gets the
    replaced entry's date and modes, so the same container and shims give the same archive.

    Returns:
        the platforms shimmed
    """
    folder = drive_shim_dir() if shim_dir is None else Path(shim_dir)
    with zipfile.ZipFile(fmu) as archive:
        members = [(info, archive.read(info)) for info in archive.infolist()]
    shimmed: list[str] = []
    rewritten: list[tuple[zipfile.ZipInfo, bytes]] = []
    for info, data in members:
        platform = _platform_of(info.filename, identifier)
        if platform is None:
            rewritten.append((info, data))
            continue
        shim = folder / platform / f"{SHIM_NAME}{SUFFIXES[platform]}"
        if not shim.is_file():
            if say is not None:
                say(
                    f"{platform}: no shim ({shim} is missing): the container's binary is kept as it is, "
                    "so it logs 'Solver configure....' as an error at every instantiation there"
                )
            rewritten.append((info, data))
            continue
        rewritten.append((_renamed(info, runtime_entry(identifier, platform)), data))
        rewritten.append((_renamed(info, info.filename), shim.read_bytes()))
        shimmed.append(platform)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for info, data in rewritten:
            archive.writestr(info, data)
    return shimmed


def _platform_of(name: str, identifier: str) -> str | None:
    """The platform of the archive entry `name` if it is the model's binary there, else None."""
    parts = name.split("/")
    if len(parts) != 3 or parts[0] != "binaries" or parts[1] not in SUFFIXES:
        return None
    return parts[1] if parts[2] == identifier + SUFFIXES[parts[1]] else None


def _renamed(info: zipfile.ZipInfo, name: str) -> zipfile.ZipInfo:
    """A new entry `name` with the date, modes and compression of `info`."""
    entry = zipfile.ZipInfo(name, date_time=info.date_time)
    entry.create_system = info.create_system
    entry.external_attr = info.external_attr
    entry.compress_type = info.compress_type
    return entry
