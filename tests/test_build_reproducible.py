"""The build is reproducible: building an FMU twice from the same tree, into other build and
output folders and from another working directory, gives byte-identical archives (fixed zip
metadata, binaries that embed no build path or time, machine data regenerated identically), for
every platform's binary: linux64 from $CC, win64 and darwin64 from zig."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BUILD_FMU = ROOT / "build_scripts" / "build_fmu.py"
sys.path.insert(0, str(ROOT / "build_scripts"))
import build_fmu  # noqa: E402

pytestmark = pytest.mark.slow


def build(model: str, base: Path, sanitize: bool, cwd: Path, env_extra: dict[str, str] | None = None) -> Path:
    out = base / "out"
    command = [sys.executable, str(BUILD_FMU), model, "--build-dir", str(base / "build"), "--out-dir", str(out)]
    env = {k: v for k, v in os.environ.items() if k != "SOURCE_DATE_EPOCH"}  # the default date
    env.update(env_extra or {})
    result = subprocess.run(
        command + (["--sanitize"] if sanitize else []), capture_output=True, text=True, cwd=cwd, env=env
    )
    assert result.returncode == 0, result.stderr
    return out / f"{model}.fmu"


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("sanitize", [False, True], ids=["release", "sanitize"])
@pytest.mark.parametrize("model", ["SRMPlant", "DPTCController"])
def test_two_builds_of_the_same_tree_are_byte_identical(model, sanitize, tmp_path):
    # the second build's folders differ in name and length, so any embedded path would show
    first = build(model, tmp_path / "a", sanitize, cwd=ROOT)
    second = build(model, tmp_path / "another build folder", sanitize, cwd=tmp_path)
    with zipfile.ZipFile(first) as one, zipfile.ZipFile(second) as other:
        entries = one.infolist()
        binaries = [e.filename for e in entries if e.filename.startswith("binaries/")]
        for name in binaries:  # names the first binary that differs, if one does
            data = one.read(name)
            assert data == other.read(name), f"{name} differs between the builds"
            print(f"{model} {name}: {len(data)} bytes, sha256 {hashlib.sha256(data).hexdigest()}")
    print(f"{model}.fmu ({'sanitize' if sanitize else 'release'}): sha256 {sha256(first)} and {sha256(second)}")
    assert sha256(first) == sha256(second)
    names = [e.filename for e in entries]
    assert names == sorted(names)
    platforms = ["linux64"] if sanitize else [p for p, t in build_fmu.TARGETS.items() if build_fmu.target_compiler(t)]
    assert binaries == sorted(f"binaries/{p}/{model}{build_fmu.TARGETS[p].suffix}" for p in platforms)
    assert {e.date_time for e in entries} == {(1980, 1, 1, 0, 0, 0)}


def test_a_fresh_zig_cache_gives_the_same_binaries(tmp_path):
    # zig compiles its C runtime (mingw-w64 CRT, macOS stubs) into a cache shared by builds: a
    # machine that starts with an empty cache, as CI does, must still get the same bytes
    if build_fmu.zig_compiler() is None:
        pytest.skip(build_fmu.missing_compiler(build_fmu.TARGETS["win64"]))
    cache = tmp_path / "zig cache"
    fresh = {"ZIG_GLOBAL_CACHE_DIR": str(cache / "global"), "ZIG_LOCAL_CACHE_DIR": str(cache / "local")}
    warm = build("DPTCController", tmp_path / "warm", False, cwd=ROOT)
    cold = build("DPTCController", tmp_path / "cold", False, cwd=ROOT, env_extra=fresh)
    assert (cache / "global").is_dir()  # the cold build did use the empty cache
    assert sha256(warm) == sha256(cold)


def test_two_builds_of_the_stepping_kernel_are_byte_identical(tmp_path):
    """The master's native kernel (build_fmu.py --kernel), built in two differently named folders
    from two working directories: the same bytes, and the two entry points the master loads."""
    libraries = []
    for base, cwd in ((tmp_path / "a", ROOT), (tmp_path / "another build folder", tmp_path)):
        command = [sys.executable, str(BUILD_FMU), "--kernel", "--build-dir", str(base)]
        result = subprocess.run(command, capture_output=True, text=True, cwd=cwd)
        assert result.returncode == 0, result.stderr
        libraries.append(base / "kernel" / "linux64" / build_fmu.KERNEL_NAME)
    assert libraries[0].read_bytes() == libraries[1].read_bytes()
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(libraries[0])], capture_output=True, text=True)
    exported = {line.split()[-1] for line in symbols.stdout.splitlines() if " T " in line}
    assert exported == {"srm_kernel_abi", "srm_kernel_advance"}
