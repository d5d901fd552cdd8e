"""Helpers for the tests that hand our FMUs to other importers or corrupt an unpacked copy:
a writable copy of the unpacked FMU, a run in libcosim (in a subprocess), a C string array."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from srm_cosim.fmi.fmu import unpacked


def copy_unpacked(path: Path, target: Path) -> Path:
    """A private writable copy of an unpacked FMU (for tests that corrupt resources)."""
    shutil.copytree(unpacked(path), target)
    return target


def c_string_array(items: list[str]) -> ctypes.Array:
    return (ctypes.c_char_p * len(items))(*[s.encode() for s in items])


def run_in_libcosim(path: Path, stop_time: float, step: float, settings: list[str]) -> dict:
    """Runs one FMU in libcosim in a subprocess (tests/libcosim_run.py: libcosim crashes the
    process when an FMU fails to instantiate) and checks that it ran to stop_time with nothing
    logged as an error. Returns the report with the last output values."""
    script = Path(__file__).resolve().parent / "libcosim_run.py"
    result = subprocess.run(
        [sys.executable, str(script), str(path), str(stop_time), str(step), *settings],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert result.returncode == 0, result.stderr
    assert "error" not in result.stderr.lower(), result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["ok"] and report["error_code"] == 0
    assert abs(report["current_time"] - stop_time) < 1e-12
    return report
