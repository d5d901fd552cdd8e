"""The build is reproducible: building an FMU twice from the same tree, into other build and
output folders and from another working directory, gives byte-identical archives (fixed zip
metadata, binaries that embed no build path, machine data regenerated identically)."""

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

pytestmark = pytest.mark.slow


def build(model: str, base: Path, sanitize: bool, cwd: Path) -> Path:
    out = base / "out"
    command = [sys.executable, str(BUILD_FMU), model, "--build-dir", str(base / "build"), "--out-dir", str(out)]
    env = {k: v for k, v in os.environ.items() if k != "SOURCE_DATE_EPOCH"}  # the default date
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
    assert sha256(first) == sha256(second)
    with zipfile.ZipFile(first) as archive:
        entries = archive.infolist()
    names = [e.filename for e in entries]
    assert names == sorted(names) and f"binaries/linux64/{model}.so" in names
    assert {e.date_time for e in entries} == {(1980, 1, 1, 0, 0, 0)}
