"""Test-side driver of one FMU through fmpy's FMU2Slave, with a logger that keeps every message.

The tests use it to set parameters by name, step at a fixed grid t = t0 + k*h and read outputs.
"""
from __future__ import annotations

import ctypes
import os
import shutil
from pathlib import Path
from typing import Iterable

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

ROOT = Path(__file__).resolve().parent.parent


def fmu_path(model: str) -> Path:
    """The FMU under test: dist/ by default, another folder (the sanitizer build) by SRM_COSIM_FMU_DIR."""
    folder = Path(os.environ.get("SRM_COSIM_FMU_DIR", ROOT / "dist"))
    if not folder.is_absolute():
        folder = ROOT / folder
    path = folder / f"{model}.fmu"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `make fmus` first")
    return path


from srm_cosim.fmu import unpacked  # noqa: E402  (one extraction cache for tests and harness)


class FmuError(RuntimeError):
    """An FMI call failed; `messages` holds what the FMU logged."""

    def __init__(self, text: str, messages: list[str]):
        super().__init__(text + ("\n" + "\n".join(messages) if messages else ""))
        self.messages = messages


class Fmu:
    """One instance of an FMU, driven by name."""

    def __init__(self, path: Path, parameters: dict | None = None, *, unzipdir: str | None = None,
                 instance_name: str = "instance", guid: str | None = None, start_time: float = 0.0,
                 initialize: bool = True):
        self.path = path
        self.unzipdir = unzipdir or unpacked(path)
        self.md = read_model_description(self.unzipdir)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.messages: list[str] = []
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self.slave = FMU2Slave(guid=guid or self.md.guid, unzipDirectory=self.unzipdir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=instance_name)
        self.time = start_time
        self.t0 = start_time
        self.steps = 0
        try:
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            raise FmuError(f"instantiation failed: {exc}", self.messages) from None
        if initialize:
            self.initialize(parameters or {})

    def _log(self, env, name, status, category, message) -> None:
        self.messages.append(f"[{status}] {category.decode()}: {message.decode()}")

    def call(self, what: str, fn, *args):
        try:
            return fn(*args)
        except Exception as exc:
            raise FmuError(f"{what}: {exc}", self.messages) from None

    def initialize(self, parameters: dict) -> None:
        self.call("setupExperiment", self.slave.setupExperiment, None, self.t0)
        self.call("enterInitializationMode", self.slave.enterInitializationMode)
        self.set(parameters)
        self.call("exitInitializationMode", self.slave.exitInitializationMode)

    def set(self, values: dict) -> None:
        for name, value in values.items():
            var = self.variables[name]
            vr = [var.valueReference]
            if var.type == "Real":
                self.call(f"setReal {name}", self.slave.setReal, vr, [float(value)])
            elif var.type == "Integer":
                self.call(f"setInteger {name}", self.slave.setInteger, vr, [int(value)])
            elif var.type == "Boolean":
                self.call(f"setBoolean {name}", self.slave.setBoolean, vr, [bool(value)])
            else:
                self.call(f"setString {name}", self.slave.setString, vr, [str(value)])

    def get(self, name: str):
        var = self.variables[name]
        getter = {"Real": self.slave.getReal, "Integer": self.slave.getInteger,
                  "Boolean": self.slave.getBoolean, "String": self.slave.getString}[var.type]
        return self.call(f"get {name}", getter, [var.valueReference])[0]

    def get_many(self, names: Iterable[str]) -> list[float]:
        return self.call("getReal", self.slave.getReal, [self.variables[n].valueReference for n in names])

    def step(self, h: float) -> None:
        if h != getattr(self, "_h", h):  # a new step size starts a new grid t0 + k*h
            self.t0, self.steps = self.time, 0
        self._h = h
        self.call(f"doStep at t={self.time}", self.slave.doStep, self.time, h)
        self.steps += 1
        self.time = self.t0 + self.steps * h

    def free(self) -> None:
        try:
            self.slave.terminate()
        except Exception:
            pass
        self.slave.freeInstance()


def copy_unpacked(path: Path, target: Path) -> Path:
    """A private writable copy of an unpacked FMU (for tests that corrupt resources)."""
    shutil.copytree(unpacked(path), target)
    return target


def c_string_array(items: list[str]):
    return (ctypes.c_char_p * len(items))(*[s.encode() for s in items])


def run_in_libcosim(path: Path, stop_time: float, step: float, settings: list[str]) -> dict:
    """Runs one FMU in libcosim in a subprocess (tests/libcosim_run.py: libcosim crashes the
    process when an FMU fails to instantiate) and checks that it ran to stop_time with nothing
    logged as an error. Returns the report with the last output values."""
    import json
    import subprocess
    import sys
    script = Path(__file__).resolve().parent / "libcosim_run.py"
    result = subprocess.run([sys.executable, str(script), str(path), str(stop_time), str(step), *settings],
                            capture_output=True, text=True, timeout=300,
                            env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert result.returncode == 0, result.stderr
    assert "error" not in result.stderr.lower(), result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["ok"] and report["error_code"] == 0
    assert abs(report["current_time"] - stop_time) < 1e-12
    return report
