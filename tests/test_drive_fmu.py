"""One FMU of the whole drive (fmu_manipulation_toolbox container): it passes fmpy's validator,
exposes the drive's inputs, outputs and parameters under clear names, and runs in fmpy and in
libcosim exactly as `srm-cosim run` couples plant and controller. Its binary is our shim
(fmu_src/drive_shim/) in front of the container's runtime: runs log nothing at warning or error
level, with the same bits as the container alone, and the embedded FMUs' messages still arrive."""

from __future__ import annotations

import ctypes
import json
import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from urllib.parse import quote

import fmu_manipulation_toolbox
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu

from srm_cosim.drive.operating_point import table_scenario
from srm_cosim.drive.run import run_drive
from srm_cosim.interop.drive_fmu import IDENTIFIER, INPUTS, build_drive_fmu
from srm_cosim.interop.drive_fmu_shim import RUNTIME_SUFFIX, SHIM_NAME, SUFFIXES, install_shim, runtime_entry
from srm_cosim.locations import drive_shim_dir, kernel_path
from srm_cosim.machine.speed import rpm_to_rad_per_s

STOP = 0.0282  # 1.5 electrical periods at 400 rpm
# what the container says when it is instantiated, at error level, whatever the importer
CONTAINER_LOG = "Solver configure"
# all it says then whatever the importer asked: its version and mode at warning level, the
# solver's start at error level (the shim's RUNTIME_NOTES, fmu_src/drive_shim/drive_shim.c)
CONTAINER_NOTES = {"FMUContainer 'V2.0'", "Solver configure....", "Container use PARALLEL mode with MONO thread."}
TOOLBOX_RESOURCES = Path(fmu_manipulation_toolbox.__file__).parent / "resources"
HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FMI2_OK, FMI2_WARNING, FMI2_ERROR = 0, 1, 3


@pytest.fixture(scope="module")
def shim_dir() -> Path:
    """drive_shim_dir() (build/drive_shim/, or SRM_COSIM_DRIVE_SHIM: the ASan+UBSan build under
    make test-sanitize), with the host's shim in it."""
    folder = drive_shim_dir()
    if not (folder / "linux64" / f"{SHIM_NAME}.so").is_file():
        raise FileNotFoundError(f"{folder}/linux64/{SHIM_NAME}.so is missing: run `make fmus` first")
    return folder


@pytest.fixture(scope="module")
def drive_fmu(tmp_path_factory, plant_fmu, controller_fmu, shim_dir) -> Path:
    return build_drive_fmu(
        tmp_path_factory.mktemp("drive") / "SRMDrive.fmu", plant_fmu, controller_fmu, shim_dir=shim_dir
    )


@pytest.fixture(scope="module")
def container_fmu(tmp_path_factory, plant_fmu, controller_fmu) -> Path:
    """The same drive FMU without the shim: the container's runtime as its binary."""
    return build_drive_fmu(tmp_path_factory.mktemp("container") / "SRMDrive.fmu", plant_fmu, controller_fmu, shim=False)


def recording_callbacks(messages: list[tuple[int, str, str]]) -> fmi2CallbackFunctions:
    """fmi2 callbacks whose logger appends (status, category, message) to `messages`, the message
    formatted by fmpy's logger proxy as fmpy's own logger gets it."""
    from fmpy import calloc, free
    from fmpy.logging import addLoggerProxy

    def logger(env, instance, status, category, message):
        messages.append((status, category.decode(), message.decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(ctypes.byref(callbacks))
    callbacks._keep = logger  # the Python function must outlive the struct's pointer to it
    return callbacks


def recorded_run(fmu: Path, start_values: dict, debug_logging: bool = False) -> tuple[np.ndarray, list]:
    """fmpy's simulate_fmu of the drive FMU with a logger recording every message: its rows and
    the messages (status, category, text)."""
    messages: list[tuple[int, str, str]] = []

    def logger(env, instance, status, category, message):
        messages.append((status, category.decode(), message.decode()))

    rows = simulate_fmu(
        str(fmu),
        stop_time=STOP,
        step_size=1e-4,
        output_interval=1e-4,
        start_values=start_values,
        logger=logger,
        debug_logging=debug_logging,
    )
    return rows, messages


def our_run(method: int, rpm: float) -> dict[str, np.ndarray]:
    run = run_drive(table_scenario(method, rpm, STOP), progress=False)
    return {"time": run.result.time, **run.result.signals["plant"], **run.result.signals["controller"]}


def operating_point(method: int, rpm: float) -> dict[str, float]:
    """The drive FMU's settings for a table point: omega in rad/s, the PI's preload the load
    plus friction (B = 0.005 N.m.s/rad). The speed goes through the scenario's conversion, so
    both runs start from the same bits (400 * 2 pi / 60 computed here differs in the last one)."""
    omega = rpm_to_rad_per_s(rpm)
    assert omega == pytest.approx(rpm * 2 * math.pi / 60, rel=1e-15)
    return {
        "controller.method": method,
        "omega_ref": omega,
        "T_load": 5.0,
        "plant.omega_0": omega,
        "controller.T_ref_0": 5.0 + 0.005 * omega,
    }


def test_the_drive_fmu_validates_and_exposes_the_drive(drive_fmu):
    assert validate_fmu(str(drive_fmu)) == []
    md = read_model_description(str(drive_fmu))
    assert md.coSimulation.modelIdentifier == "SRMDrive"
    assert float(md.defaultExperiment.stepSize) == 1e-4
    by_causality: dict[str, set[str]] = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, set()).add(v.name)
    assert by_causality["input"] == {"omega_ref", "T_load", "T_ref_in"}
    for name in ("i[1]", "i[2]", "i[3]", "T_e", "T_e_mean", "omega", "theta", "duty[1]", "duty[3]", "T_ref"):
        assert name in by_causality["output"]
    for name in ("controller.method", "plant.pwm_mode", "plant.omega_0", "controller.T_ref_0", "plant.U_dc"):
        assert name in by_causality["parameter"]


@pytest.mark.parametrize("method, rpm", [(4, 400.0), (1, 800.0)])
def test_fmpy_runs_the_drive_fmu_as_our_master_does(drive_fmu, method, rpm):
    rows = simulate_fmu(
        str(drive_fmu),
        stop_time=STOP,
        step_size=1e-4,
        output_interval=1e-4,
        start_values=operating_point(method, rpm),
    )
    ours = our_run(method, rpm)
    assert len(rows) == len(ours["time"])
    assert np.allclose(rows["time"], ours["time"], rtol=0, atol=1e-15)
    compared = [n for n in rows.dtype.names[1:] if n in ours]
    assert set(compared) == set(ours) - {"time"}  # every output of both FMUs
    # the container steps both FMUs from the same outputs (parallel: Jacobi) at its own t0 + k*h,
    # as our master does: the same calls with the same arguments, so the same bits
    for name in compared:
        assert np.array_equal(rows[name].astype(float), ours[name]), name


@pytest.mark.slow
def test_libcosim_runs_the_drive_fmu_as_our_master_does(drive_fmu, tmp_path):
    out = tmp_path / "libcosim.json"
    settings = [f"{k}={v!r}" for k, v in operating_point(4, 400.0).items()]
    script = Path(__file__).resolve().parent / "libcosim_ssp_run.py"
    proc = subprocess.run(
        [sys.executable, str(script), "fmu", str(drive_fmu), str(STOP), "1e-4", str(out), *settings],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert proc.returncode == 0, proc.stderr
    # what libcosim logs as errors: its FMI Library on two of the container's variables (read from
    # the model description, before any binary runs); from the FMU itself, through the shim,
    # nothing at all (without it: the container's notes, its solver line as an error)
    errors = [line for line in proc.stderr.splitlines() if "[error]" in line]
    assert all("Start attribute is required" in line for line in errors), errors
    assert not [line for line in proc.stderr.splitlines() if "FMI status=" in line], proc.stderr
    report = json.loads(out.read_text())
    assert report["ok"] and report["current_time_ns"] == round(STOP * 1e9)
    signals = report["slaves"]["drive"]
    ours = our_run(4, 400.0)
    assert signals["time_ns"] == [k * 100_000 for k in range(1, len(ours["time"]))]
    for name, values in signals.items():
        if name != "time_ns":
            assert np.array_equal(np.array(values, dtype=float), ours[name][1:]), name


def test_the_drive_fmu_carries_the_units_of_the_fmus_it_wraps(drive_fmu, plant_fmu, controller_fmu):
    """Issue 22, item 10: the container declared no UnitDefinitions and no unit (omega_ref: rad/s
    or rpm?). Every Real variable now has its embedded variable's unit and display unit, and the
    unit definitions are the embedded FMUs' (fmpy validates the references)."""
    md = read_model_description(str(drive_fmu))
    embedded = {
        "plant": read_model_description(str(plant_fmu)),
        "controller": read_model_description(str(controller_fmu)),
    }
    own = {role: {v.name: v for v in m.modelVariables} for role, m in embedded.items()}
    assert {u.name for u in md.unitDefinitions} == {u.name for m in embedded.values() for u in m.unitDefinitions}
    checked = 0
    for var in md.modelVariables:
        if var.type != "Real" or var.causality == "independent":
            continue
        role, _, rest = var.name.partition(".")
        if rest and role in own:
            source = own[role][rest]
        elif var.causality == "input":
            source = own[INPUTS[var.name][0][0]][INPUTS[var.name][0][1]]
        else:
            source = next(
                own[r][var.name] for r in own if var.name in own[r] and own[r][var.name].causality == "output"
            )
        assert (var.unit, var.displayUnit) == (source.unit, source.displayUnit), var.name
        checked += 1
    assert checked > 60
    by_name = {v.name: v for v in md.modelVariables}
    assert (by_name["omega_ref"].unit, by_name["omega_ref"].displayUnit) == ("rad/s", "rpm")


# ------------------------------------------------------------------------------------- the shim
def archive_platforms(fmu: Path) -> set[str]:
    with zipfile.ZipFile(fmu) as archive:
        return {n.split("/")[1] for n in archive.namelist() if n.startswith("binaries/") and n.count("/") == 2}


def test_the_drive_fmus_binary_is_the_shim_with_the_container_runtime_beside_it(drive_fmu, container_fmu, shim_dir):
    built = set((shim_dir / "platforms.txt").read_text().split())
    container = archive_platforms(container_fmu)
    assert archive_platforms(drive_fmu) == container  # the shim adds no platform
    assert container & built, "no platform of the container has a shim"
    with zipfile.ZipFile(drive_fmu) as archive:
        for platform in sorted(container):
            binary = archive.read(f"binaries/{platform}/{IDENTIFIER}{SUFFIXES[platform]}")
            runtime = (TOOLBOX_RESOURCES / platform / f"container{SUFFIXES[platform]}").read_bytes()
            if platform in built:
                assert binary == (shim_dir / platform / f"{SHIM_NAME}{SUFFIXES[platform]}").read_bytes(), platform
                assert archive.read(runtime_entry(IDENTIFIER, platform)) == runtime, platform
            else:
                assert binary == runtime, platform
    print(f"\nshimmed: {', '.join(sorted(container & built))}")


def test_a_platform_without_a_shim_keeps_the_container_and_the_export_says_so(container_fmu, shim_dir, tmp_path):
    only_linux = tmp_path / "shims"
    shutil.copytree(shim_dir / "linux64", only_linux / "linux64")
    fmu = shutil.copyfile(container_fmu, tmp_path / "SRMDrive.fmu")
    said: list[str] = []
    assert install_shim(fmu, IDENTIFIER, only_linux, said.append) == ["linux64"]
    others = sorted(archive_platforms(container_fmu) - {"linux64"})
    assert sorted(line.split(":")[0] for line in said) == others and all("is missing" in line for line in said), said
    with zipfile.ZipFile(fmu) as archive, zipfile.ZipFile(container_fmu) as original:
        for platform in others:
            name = f"binaries/{platform}/{IDENTIFIER}{SUFFIXES[platform]}"
            assert archive.read(name) == original.read(name)
            assert runtime_entry(IDENTIFIER, platform) not in archive.namelist()


def test_installing_the_shim_adds_no_difference_of_its_own(container_fmu, shim_dir, tmp_path):
    """The container writes a new GUID and date at every build, so two exports differ; the shim's
    step does not add to that: the same container and shims give the same bytes, and the shim
    entries carry the replaced entry's date and modes."""
    copies = [shutil.copyfile(container_fmu, tmp_path / f"{k}.fmu") for k in range(2)]
    for fmu in copies:
        install_shim(fmu, IDENTIFIER, shim_dir)
    assert copies[0].read_bytes() == copies[1].read_bytes()
    with zipfile.ZipFile(container_fmu) as original, zipfile.ZipFile(copies[0]) as shimmed:
        before = {i.filename: i for i in original.infolist()}
        for info in shimmed.infolist():
            source = before.get(info.filename) or before[info.filename.replace(RUNTIME_SUFFIX, "")]
            assert (info.date_time, info.external_attr) == (source.date_time, source.external_attr), info.filename


@pytest.mark.robustness
def test_a_run_through_the_shim_logs_nothing_at_warning_or_error_and_gives_the_same_bits(drive_fmu, container_fmu):
    """Issue 22: every run of the container alone logs "Solver configure...." as an error (and its
    version and mode as warnings); through the shim, nothing at warning level or above, and every
    value of every output at every step is the container's, bit for bit."""
    start = operating_point(4, 400.0)
    before_rows, before = recorded_run(container_fmu, start)
    after_rows, after = recorded_run(drive_fmu, start)
    assert (FMI2_ERROR, "Error", "Solver configure....") in before
    assert {text for status, _, text in before if status >= FMI2_WARNING} == CONTAINER_NOTES
    assert [m for m in after if m[0] >= FMI2_WARNING] == []
    assert not any(CONTAINER_LOG in text for _, _, text in after)
    assert after_rows.dtype == before_rows.dtype and after_rows.tobytes() == before_rows.tobytes()
    print(
        f"\nmessages at warning or above: {len(before)} without the shim, {len(after)} with it; "
        f"{after_rows.size} rows x {len(after_rows.dtype.names)} columns bit-identical"
    )


@pytest.mark.robustness
def test_with_debug_logging_the_shim_forwards_every_message_and_the_notes_as_information(drive_fmu, container_fmu):
    def comparable(messages):  # the folders fmpy extracts each FMU to differ
        return [(s, c, re.sub(r"'[^']*/resources/", "'<dir>/resources/", t)) for s, c, t in messages]

    _, before = recorded_run(container_fmu, operating_point(4, 400.0), debug_logging=True)
    _, after = recorded_run(drive_fmu, operating_point(4, 400.0), debug_logging=True)
    assert len(before) > 20  # the runtime's own information: loading, ports, instantiation
    expected = [(FMI2_OK, "Info", t) if t in CONTAINER_NOTES else (s, c, t) for s, c, t in comparable(before)]
    assert comparable(after) == expected


@pytest.mark.robustness
def test_an_embedded_fmus_error_reaches_the_importer_through_the_shim(drive_fmu, container_fmu):
    """The plant refuses R < 0 in fmi2ExitInitializationMode with a message naming it: the
    container forwards it to its logger, the shim to the importer's, with its status."""
    start = {**operating_point(4, 400.0), "plant.R": -1.0}
    seen = {}
    for name, fmu in (("container", container_fmu), ("shim", drive_fmu)):
        messages: list[tuple[int, str, str]] = []

        def logger(env, instance, status, category, message, messages=messages):
            messages.append((status, category.decode(), message.decode()))

        with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
            simulate_fmu(str(fmu), stop_time=STOP, step_size=1e-4, start_values=start, logger=logger)
        seen[name] = [m for m in messages if "parameter 'R'" in m[2]]
    assert seen["shim"] and all(status == FMI2_ERROR for status, _, _ in seen["shim"]), seen
    assert seen["shim"] == seen["container"]
    print(f"\nforwarded: {seen['shim'][0]}")


def unpacked_copy(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return folder


def instantiate_unpacked(folder: Path, fmu: Path) -> list[tuple[int, str, str]]:
    """fmi2Instantiate of the unpacked drive FMU's linux64 binary, which must fail: the messages."""
    md = read_model_description(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=IDENTIFIER, instanceName="drive")
    messages: list[tuple[int, str, str]] = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(callbacks=recording_callbacks(messages))
    slave.freeLibrary()
    return messages


@pytest.mark.robustness
def test_without_its_runtime_the_shim_refuses_to_instantiate_with_one_line_naming_the_file(drive_fmu, tmp_path):
    folder = unpacked_copy(drive_fmu, tmp_path / "drive")
    runtime = folder / runtime_entry(IDENTIFIER, "linux64")
    runtime.unlink()
    messages = instantiate_unpacked(folder, drive_fmu)
    assert len(messages) == 1, messages
    status, category, text = messages[0]
    assert (status, category) == (FMI2_ERROR, "Error")
    assert f"cannot load the container runtime {runtime}" in text and "\n" not in text, text
    print(f"\nlogged: {text}")


@pytest.mark.robustness
def test_a_runtime_without_the_fmi2_functions_is_refused_by_name(drive_fmu, tmp_path):
    library = kernel_path()  # a shared library of ours with no fmi2 function
    if not library.is_file():
        pytest.skip(f"{library} is not built")
    folder = unpacked_copy(drive_fmu, tmp_path / "drive")
    runtime = folder / runtime_entry(IDENTIFIER, "linux64")
    shutil.copyfile(library, runtime)
    messages = instantiate_unpacked(folder, drive_fmu)
    assert [(s, c) for s, c, _ in messages] == [(FMI2_ERROR, "Error")], messages
    assert messages[0][2] == f"the container runtime {runtime} has no function fmi2GetTypesPlatform"


@pytest.mark.robustness
def test_the_shim_answers_version_and_platform_alone_and_refuses_a_null_instance(shim_dir):
    """fmpy and libcosim's FMI Library may ask for the version and the types platform before any
    instance exists: the shim answers them itself. A NULL instance is an fmi2Error, never a crash."""
    shim = ctypes.CDLL(str(shim_dir / "linux64" / f"{SHIM_NAME}.so"))
    for name in ("fmi2GetVersion", "fmi2GetTypesPlatform"):
        getattr(shim, name).restype = ctypes.c_char_p
    assert (shim.fmi2GetVersion(), shim.fmi2GetTypesPlatform()) == (b"2.0", b"default")
    shim.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert shim.fmi2DoStep(None, 0.0, 1e-4, 1) == FMI2_ERROR
    vr, value = (ctypes.c_uint * 1)(0), (ctypes.c_double * 1)()
    assert shim.fmi2GetReal(None, vr, ctypes.c_size_t(1), value) == FMI2_ERROR
    for name in ("fmi2Terminate", "fmi2Reset", "fmi2EnterInitializationMode", "fmi2CancelStep"):
        assert getattr(shim, name)(None) == FMI2_ERROR, name
    shim.fmi2FreeInstance(None)
    shim.fmi2Instantiate.restype = ctypes.c_void_p
    assert shim.fmi2Instantiate(b"drive", 1, b"guid", b"file:///nowhere", None, 0, 0) is None


@pytest.mark.slow
def test_fmutool_checks_the_drive_fmu(drive_fmu):
    fmutool = Path(sys.executable).parent / "fmutool"
    if not fmutool.exists():
        pytest.skip("fmutool (fmu_manipulation_toolbox, the test extra) is not installed")
    result = subprocess.run([str(fmutool), "-input", str(drive_fmu), "-check"], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "compliant with FMI-2.0" in result.stdout + result.stderr
    assert "No semantic error" in result.stdout + result.stderr


@pytest.mark.slow
def test_fmusim_runs_the_drive_fmu_cleanly(drive_fmu, tmp_path):
    fmusim = shutil.which("fmi-sim")  # as tests/test_reference_importers.py finds it
    if fmusim is None:
        pytest.skip("the Rust fmusim (fmi-sim) is not on PATH: `make fmi-sim` or `cargo install fmi-sim`")
    out = tmp_path / "fmusim.csv"
    args = [fmusim, "--model", str(drive_fmu), "--output-file", str(out), "co-simulation"]
    args += ["--output-interval", "0.0001", "-s", "0.0", "-f", repr(STOP)]
    for name, value in operating_point(4, 400.0).items():
        args += ["--init-values", f"{name}={value!r}"]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert CONTAINER_LOG not in proc.stdout + proc.stderr
    assert out.stat().st_size > 0


def windows_path(path: Path) -> str:
    """The path under wine's default drive Z:, which maps the root of the Unix file system."""
    return "Z:" + str(path.resolve()).replace("/", "\\")


@pytest.mark.slow
def test_the_win64_shim_runs_under_wine_as_the_linux64_one(drive_fmu, container_fmu, tmp_path):
    """tests/c/fmu_steps.c (the host layer's logger prints every message on stderr) built for Windows
    runs the drive FMU's win64 binary under wine: the shim finds the runtime beside it, drops its
    notes, and the outputs are the container's alone, bit for bit (and the linux64 run's within
    1e-12)."""
    sys.path.insert(0, str(ROOT / "build_scripts"))
    import build_fmu

    zig, runner = build_fmu.zig_compiler(), shutil.which("wine") or shutil.which("wine64")
    if zig is None or runner is None:
        pytest.skip("no zig to build the Windows driver, or no wine to run it")
    if "win64" not in archive_platforms(drive_fmu):
        pytest.skip("the drive FMU has no win64 binary")
    source = [HERE / "c" / "fmu_steps.c"]
    native = build_fmu.compile_program(source, tmp_path / "fmu_steps", libs=["-ldl"])
    exe = build_fmu.compile_program(
        source, tmp_path / "fmu_steps.exe", flags=["-s"], libs=[], compiler=[*zig, "-target", "x86_64-windows-gnu"]
    )
    md = read_model_description(str(drive_fmu))
    variables = {v.name: v for v in md.modelVariables}
    items = [
        f"{'r' if variables[n].type == 'Real' else 'i'}{variables[n].valueReference}={v!r}"
        for n, v in operating_point(1, 400.0).items()
    ]
    items += [f"o{variables[n].valueReference}" for n in ("i[1]", "i[2]", "T_e", "omega", "duty[1]")]
    env = {
        **os.environ,
        "WINEPREFIX": str(tmp_path / "wine"),
        "WINEDEBUG": "-all",
        "WINEDLLOVERRIDES": "mscoree,mshtml=",
    }

    def run(command: list[str], fmu: Path, platform: str) -> tuple[np.ndarray, str]:
        folder = unpacked_copy(fmu, tmp_path / f"{fmu.parent.name}-{platform}")
        library = folder / "binaries" / platform / f"{IDENTIFIER}{SUFFIXES[platform]}"
        if platform == "win64":
            location, resources = windows_path(library), "file:///Z:" + quote(str((folder / "resources").resolve()))
        else:
            location, resources = str(library), (folder / "resources").as_uri()
        proc = subprocess.run(
            [*command, location, resources, md.guid, "50", "1e-4", *items],
            capture_output=True,
            text=True,
            timeout=600,
            env=env,
        )
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
        return np.array([[float(x) for x in line.split()] for line in proc.stdout.splitlines()]), proc.stderr

    windows, windows_log = run([runner, str(exe)], drive_fmu, "win64")
    linux, linux_log = run([str(native)], drive_fmu, "linux64")
    before, before_log = run([runner, str(exe)], container_fmu, "win64")
    assert CONTAINER_LOG in before_log
    assert CONTAINER_LOG not in windows_log and CONTAINER_LOG not in linux_log
    assert windows.shape == (50, 6) and np.ptp(linux[:, 1:], axis=0).max() > 0.0
    np.testing.assert_array_equal(windows, before)  # the shim changes no value on Windows either
    # Windows' and glibc's libm differ in the last bit here and there (tests/test_binaries.py)
    np.testing.assert_allclose(windows, linux, rtol=1e-12, atol=1e-12)


@pytest.mark.robustness
def test_two_instances_of_the_drive_fmu_in_one_process_are_independent(drive_fmu, tmp_path):
    """The shim keeps everything per instance: two instances at different operating points,
    stepped in turn, give each the bits of the same instance run alone."""
    folder = unpacked_copy(drive_fmu, tmp_path / "drive")
    md = read_model_description(str(drive_fmu))
    variables = {v.name: v for v in md.modelVariables}
    outputs = [variables[n].valueReference for n in ("i[1]", "i[2]", "T_e", "omega", "duty[1]")]

    def start(name: str, method: int, rpm: float) -> FMU2Slave:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=IDENTIFIER, instanceName=name)
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        for key, value in operating_point(method, rpm).items():
            var = variables[key]
            (slave.setReal if var.type == "Real" else slave.setInteger)([var.valueReference], [value])
        slave.exitInitializationMode()
        return slave

    def step_all(slaves: list[FMU2Slave], steps: int) -> list[list[list[float]]]:
        rows: list[list[list[float]]] = [[] for _ in slaves]
        for k in range(steps):
            for slave, row in zip(slaves, rows):
                slave.doStep(k * 1e-4, 1e-4)
                row.append(slave.getReal(outputs))
        return rows

    alone = start("alone", 4, 400.0)
    (reference,) = step_all([alone], 100)
    alone.terminate()
    alone.freeInstance()
    first, second = start("first", 4, 400.0), start("second", 1, 800.0)
    together = step_all([first, second], 100)
    for slave in (first, second):
        slave.terminate()
        slave.freeInstance()
    assert together[0] == reference
    assert together[1] != reference  # the other operating point really ran
