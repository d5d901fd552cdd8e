"""Our FMUs as FMI 3.0 Co-Simulation (issue 21): dist/fmi3/*.fmu, built from the same model cores
by fmu_src/common/fmi3_cs.c and described from the same XML (build_scripts/gen_fmi3_description.py).

They validate in fmpy and fmutool, carry a binary per FMI 3.0 platform folder that exports the
FMI 3.0 functions and nothing else, and compute what the FMI 2.0 builds compute, bit for bit: the
shipped reference cases in our master (and `srm-cosim verify` on them, strict), each FMU alone in
fmpy's simulate_fmu, and a second FMI 3.0 importer (the Rust fmi-sim, where installed). FMU state
works as on the FMI 2.0 build; bad calls are fmi3Error with a message."""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.locations import fmu3_path, fmu_path
from srm_cosim.traces.run import assign_roles, run_case
from srm_cosim.traces.store import REFERENCES, find_cases
from srm_cosim.traces.verify import verify

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "build_scripts"))
import build_fmu  # noqa: E402
import gen_fmi3_description  # noqa: E402

MODELS = ["SRMPlant", "DPTCController"]
FMI3_PLATFORMS = build_fmu.FMI3_PLATFORMS
SANITIZED = "sanitize" in os.environ.get("SRM_COSIM_FMU_DIR", "")
# every function fmi3Functions.h declares: a CS-only FMU exports them all, what it has not answers
# fmi3Error with the reason
FMI3_HEADER = Path(build_fmu.fmi_headers()) / "fmi3Functions.h"
FMI3_FUNCTIONS = frozenset(re.findall(r"#define (fmi3[A-Za-z0-9]+)\s+fmi3FullName", FMI3_HEADER.read_text()))
TOOLCHAIN_EXPORTS = {"x86_64-darwin": {"_mh_dylib_header", "__dso_handle"}}
TOOLCHAIN_EXPORTS["aarch64-darwin"] = TOOLCHAIN_EXPORTS["x86_64-darwin"]
PLANT_START = {"speed_mode": 1, "omega_set": 41.9, "duty[1]": 0.3, "duty[2]": -1.0}


def built(path: Path) -> Path:
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `make fmus` (or `make test`) first")
    return path


_UNPACKED: dict[Path, str] = {}


def unpacked(fmu: Path) -> str:
    """The FMU extracted once per test session (srm_cosim's cache keeps the FMI 2.0 folders only)."""
    import tempfile

    from fmpy import extract

    if fmu not in _UNPACKED:
        _UNPACKED[fmu] = extract(str(fmu), tempfile.mkdtemp(prefix=f"{fmu.stem}-fmi3-"))
    return _UNPACKED[fmu]


def read_md(fmu: Path):
    """fmpy's own reading of the model description: FMI 3.0 types as FMI 3.0 names them."""
    from fmpy import read_model_description

    return read_model_description(str(fmu))


@pytest.fixture(params=MODELS)
def model(request) -> str:
    return request.param


@pytest.fixture
def fmu3(model) -> Path:
    return built(fmu3_path(model))


@pytest.fixture
def fmu2(model) -> Path:
    return built(fmu_path(model))


# ---------------------------------------------------------------------------------- descriptions


def test_fmpy_validation_reports_no_problem(fmu3):
    from fmpy import supported_platforms
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu3)) == []
    assert "linux64" in supported_platforms(str(fmu3))  # fmpy names FMI 3.0's x86_64-linux so


def test_fmutool_check_reports_no_problem(fmu3):
    fmutool = Path(sys.executable).parent / "fmutool"
    if not fmutool.exists():
        pytest.skip("fmutool (fmu_manipulation_toolbox, the test extra) is not installed")
    result = subprocess.run([str(fmutool), "-input", str(fmu3), "-check"], capture_output=True, text=True, timeout=120)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert "seems to be compliant with FMI-3.0" in output
    assert "No semantic error" in output
    assert "ERROR" not in output and "WARNING" not in output, output


def test_variables_are_the_fmi2_builds_with_the_same_names_and_value_references(fmu2, fmu3):
    md2, md3 = read_md(fmu2), read_md(fmu3)
    assert md3.fmiVersion == "3.0" and md3.guid == md2.guid  # instantiationToken = the GUID
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    two = {v.name: (v.valueReference, types[v.type], v.causality, v.start, v.unit) for v in md2.modelVariables}
    three = {v.name: (v.valueReference, v.type, v.causality, v.start, v.unit) for v in md3.modelVariables}
    assert three.pop("time") == (gen_fmi3_description.TIME_VR, "Float64", "independent", None, "s")
    assert three == two
    # the C layer answers for the same value reference of time
    assert f"#define TIME_VR {gen_fmi3_description.TIME_VR}u" in (ROOT / "fmu_src/common/fmi3_cs.c").read_text()
    outputs2 = sorted(u.variable.valueReference for u in md2.outputs)
    assert sorted(u.variable.valueReference for u in md3.outputs) == outputs2
    assert all(u.dependencies == [] for u in md3.outputs)  # no direct feedthrough, as in FMI 2.0
    cs2, cs3 = md2.coSimulation, md3.coSimulation
    assert cs3.canHandleVariableCommunicationStepSize == cs2.canHandleVariableCommunicationStepSize
    assert cs3.canGetAndSetFMUstate and cs3.canSerializeFMUstate and not cs3.hasEventMode


def test_the_controller_declares_its_period_and_the_plant_its_step_statistics_as_discrete():
    md = read_md(built(fmu3_path("DPTCController")))
    ts = next(v for v in md.modelVariables if v.name == "Ts")
    assert not md.coSimulation.canHandleVariableCommunicationStepSize
    assert float(md.coSimulation.fixedInternalStepSize) == float(ts.start) == 1e-4
    plant = {v.name: v for v in read_md(built(fmu3_path("SRMPlant"))).modelVariables}
    statistics = ["T_e_mean", "T_e_min", "T_e_max", "i_sq_mean", "T_e_sq_mean", "v_mean[1]", "v_mean[3]"]
    assert all(plant[n].variability == "discrete" for n in statistics)
    assert all(plant[n].variability == "continuous" for n in ["i[1]", "psi[2]", "T_e", "theta", "omega", "P_cu"])
    assert read_md(built(fmu3_path("SRMPlant"))).coSimulation.fixedInternalStepSize is None


def test_sources_carry_a_build_description_of_the_fmi3_layer(fmu3, model):
    with zipfile.ZipFile(fmu3) as archive:
        names = archive.namelist()
        build = ET.fromstring(archive.read("sources/buildDescription.xml"))
    files = [f.get("name") for f in build.iter("SourceFile")]
    assert build.find("BuildConfiguration").get("modelIdentifier") == model
    assert "fmi3_cs.c" in files and "fmi2_cs.c" not in files
    assert all(f"sources/{name}" in names for name in files)
    assert "sources/fmi2_cs.c" not in names


@pytest.mark.slow
def test_fmpy_compile_rebuilds_the_controller_from_its_build_description(tmp_path):
    from fmpy import simulate_fmu

    shipped = built(fmu3_path("DPTCController"))
    rebuilt = tmp_path / shipped.name
    with zipfile.ZipFile(shipped) as source, zipfile.ZipFile(rebuilt, "w") as target:
        for info in source.infolist():
            if not info.filename.startswith("binaries/"):
                target.writestr(info, source.read(info))
    result = subprocess.run(
        [sys.executable, "-m", "fmpy", "compile", str(rebuilt)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    start = {"omega": 41.9, "i[1]": 3.0, "theta": 0.1, "method": 4}
    runs = [simulate_fmu(str(f), start_values=start, stop_time=0.01, output_interval=1e-4) for f in (shipped, rebuilt)]
    for name in runs[0].dtype.names:
        np.testing.assert_allclose(runs[1][name], runs[0][name], rtol=1e-12, atol=1e-12, err_msg=name)


# ---------------------------------------------------------------------------------- binaries


def _binary(fmu: Path, model: str, platform: str) -> bytes:
    suffix = {"linux": ".so", "windows": ".dll", "darwin": ".dylib"}[platform.split("-")[1]]
    with zipfile.ZipFile(fmu) as archive:
        name = f"binaries/{platform}/{model}{suffix}"
        if name not in archive.namelist():
            pytest.skip(f"{fmu.name} has no {name} (its compiler was missing at build time)")
        return archive.read(name)


def test_every_fmi3_platform_with_a_compiler_here_is_shipped(fmu3):
    present = [
        t.platform for p, ts in build_fmu.FMI3_TARGETS.items() for t in ts if build_fmu.target_compiler(t) is not None
    ]
    if SANITIZED:
        present = ["x86_64-linux"]
    assert build_fmu.platforms_of(fmu3) == present


@pytest.mark.parametrize("platform", FMI3_PLATFORMS)
def test_binary_exports_the_fmi3_functions_and_nothing_else(fmu3, model, platform):
    lief = pytest.importorskip("lief")
    lief.logging.disable()
    data = list(_binary(fmu3, model, platform))
    if platform == "x86_64-linux":
        elf = lief.ELF.parse(data)
        assert elf.header.machine_type == lief.ELF.ARCH.X86_64
        names, libraries = {s.name for s in elf.exported_symbols}, list(elf.libraries)
        if not SANITIZED:
            assert set(libraries) <= {"libc.so.6", "libm.so.6"}
    elif platform == "x86_64-windows":
        pe = lief.PE.parse(data)
        assert pe.header.machine == lief.PE.Header.MACHINE_TYPES.AMD64
        assert pe.get_export().name == f"{model}.dll"
        names = {e.name for e in pe.get_export().entries}
        libraries = [lib.name for lib in pe.imports]
        assert all(n.upper() == "KERNEL32.DLL" or n.lower().startswith("api-ms-win-crt-") for n in libraries)
    else:
        fat = lief.MachO.parse(data)
        assert fat is not None and fat.size == 1, "FMI 3.0 has a folder per architecture: one thin dylib each"
        macho = fat.at(0)
        cpu = {"x86_64-darwin": lief.MachO.Header.CPU_TYPE.X86_64, "aarch64-darwin": lief.MachO.Header.CPU_TYPE.ARM64}
        assert macho.header.cpu_type == cpu[platform]
        assert macho.header.file_type == lief.MachO.Header.FILE_TYPE.DYLIB
        assert list(macho.build_version.minos) == [11, 0, 0]
        if platform == "aarch64-darwin":
            assert macho.has_code_signature
        names = {s.name[1:] for s in macho.exported_symbols if s.name.startswith("_")}
        libraries = [lib.name for lib in macho.libraries if lib.command != lief.MachO.LoadCommand.TYPE.ID_DYLIB]
        assert libraries == ["/usr/lib/libSystem.B.dylib"]
    assert FMI3_FUNCTIONS - names == set()
    assert names - FMI3_FUNCTIONS - TOOLCHAIN_EXPORTS.get(platform, set()) == set()


@pytest.mark.slow
def test_the_build_is_reproducible_from_the_same_tree(tmp_path):
    """Two builds in two build folders give the same bytes (the linux64 binary, the archive)."""
    if SANITIZED:
        pytest.skip("the release build's property")
    fmus = []
    for k in range(2):
        build = tmp_path / f"b{k}"
        build_fmu.build("DPTCController", tmp_path / f"o{k}", build, False, (), ["linux64"], fmi=3)
        fmus.append((tmp_path / f"o{k}" / "DPTCController.fmu").read_bytes())
    assert fmus[0] == fmus[1]


# ---------------------------------------------------------------------------------- in our master


@pytest.mark.physics
def test_every_reference_case_runs_bit_for_bit_as_on_the_fmi2_builds():
    three = [built(fmu3_path(m)) for m in MODELS]
    two = {path: built(fmu_path(path.stem)) for path in three}
    cases = find_cases(REFERENCES, None)
    assert len(cases) >= 24
    compared = 0
    for case in cases:
        roles = assign_roles(case, three)
        assert roles and set(roles.values()) <= set(three), case.name
        second = run_case(case, roles)
        first = run_case(case, {role: two[path] for role, path in roles.items()})
        assert first.keys() == second.keys()
        for label, trace in first.items():
            for signal, values in trace.items():
                assert np.array_equal(values, second[label][signal]), f"{case.name}/{label}: {signal} differs"
                compared += 1
    print(f"{len(cases)} cases, {compared} signals equal bit for bit on the FMI 2.0 and FMI 3.0 builds")


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
def test_the_native_kernel_steps_the_fmi3_builds_as_python_does_and_as_the_fmi2_builds(coupling):
    """Our FMI 3.0 builds are Float64 and Int32 scalars: the native kernel steps them (through
    fmi3SetFloat64 / fmi3DoStep / fmi3GetFloat64 / fmi3GetInt32) with the Python loop's bits and
    the FMI 2.0 builds' bits."""
    three = {"plant": built(fmu3_path("SRMPlant")), "controller": built(fmu3_path("DPTCController"))}
    two = {"plant": built(fmu_path("SRMPlant")), "controller": built(fmu_path("DPTCController"))}
    scenario = Scenario(stop_time=0.05)
    runs = {
        (name, kernel): run_drive(scenario, **fmus, coupling=coupling, kernel=kernel, progress=False).result
        for name, fmus in (("fmi3", three), ("fmi2", two))
        for kernel in ("native", "python")
    }
    assert runs[("fmi3", "native")].kernel == "native" and not any(
        "kernel" in n for n in runs[("fmi3", "native")].notes
    )
    for key, result in runs.items():
        for fmu in ("plant", "controller"):
            for signal, values in result.of(fmu).items():
                assert np.array_equal(values, runs[("fmi2", "native")].of(fmu)[signal]), (key, fmu, signal)


def test_verify_passes_strict_on_the_fmi3_builds():
    given = [built(fmu3_path("SRMPlant")), built(fmu3_path("DPTCController"))]
    outcomes = verify(given, mode="strict")
    assert len(outcomes) >= 24 and all(o.passed for o in outcomes), [o.error for o in outcomes if not o.passed]
    assert all(set(o.fmus.values()) <= set(given) for o in outcomes)  # run on these, not on ours


# ---------------------------------------------------------------------------------- in fmpy


@pytest.mark.physics
def test_fmpy_simulates_each_fmi3_build_alone_as_the_fmi2_build(fmu2, fmu3, model):
    from fmpy import simulate_fmu

    start = PLANT_START if model == "SRMPlant" else {"omega": 41.9, "i[1]": 3.0, "theta": 0.1, "method": 4}
    runs = [simulate_fmu(str(f), start_values=start, stop_time=0.02, output_interval=1e-4) for f in (fmu2, fmu3)]
    assert len(runs[0]) == len(runs[1]) == 201
    for name in runs[0].dtype.names:
        assert np.array_equal(runs[0][name], runs[1][name]), name
    assert np.ptp(runs[1][runs[1].dtype.names[1]]) > 0  # it did something


# ---------------------------------------------------------------------------------- the C API


class Api:
    """An FMI 3.0 build through fmpy's FMU3Slave, with its messages collected."""

    def __init__(self, fmu: Path, **instantiate):
        from fmpy.fmi3 import FMU3Slave

        self.md = read_md(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[str] = []
        self.slave = FMU3Slave(
            guid=self.md.guid,
            unzipDirectory=unpacked(fmu),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="under_test",
        )
        self.slave.instantiate(logMessage=self._log, **instantiate)

    def _log(self, env, status, category, message):
        self.messages.append(message.decode())

    def outputs(self) -> list[float]:
        names = [v.name for v in self.md.modelVariables if v.causality == "output" and v.type == "Float64"]
        return self.slave.getFloat64([self.vr[n] for n in names])

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


def _stepped(fmu: Path, steps: int) -> Api:
    api = Api(fmu)
    api.slave.enterInitializationMode(startTime=0.0)
    if "omega_set" in api.vr:  # the plant
        api.slave.setFloat64([api.vr[n] for n in ("duty[1]", "omega_set")], [0.4, 41.9])
        api.slave.setInt32([api.vr["speed_mode"]], [1])
    else:
        api.slave.setFloat64([api.vr[n] for n in ("omega", "i[1]", "theta")], [41.9, 3.0, 0.2])
    api.slave.exitInitializationMode()
    for k in range(steps):
        api.slave.doStep(k * 1e-4, 1e-4)
    return api


@pytest.mark.robustness
def test_fmu_state_get_set_and_serialize_restore_bit_for_bit(fmu3):
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import fmi3FMUState

    api = _stepped(fmu3, 30)
    state = api.slave.getFMUState()
    blob = api.slave.serializeFMUState(state)
    after = []
    for k in range(30, 40):
        api.slave.doStep(k * 1e-4, 1e-4)
        after.append(api.outputs())
    for restore in ("get", "deserialize"):
        if restore == "get":
            api.slave.setFMUState(state)
        else:
            restored = fmi3FMUState()
            api.slave.deserializeFMUState(blob, restored)
            api.slave.setFMUState(restored)
            api.slave.freeFMUState(restored)
        again = []
        for k in range(30, 40):
            api.slave.doStep(k * 1e-4, 1e-4)
            again.append(api.outputs())
        assert again == after, restore
    api.slave.freeFMUState(state)
    # a state of the FMI 2.0 build (another layer) or a truncated one is refused with a message
    for bad in (b"SRMS" + blob[4:], blob[:-3]):
        with pytest.raises(FMICallException):
            api.slave.deserializeFMUState(bad, fmi3FMUState())
    assert any("bad magic number" in m for m in api.messages)
    assert any("truncated or of another size" in m for m in api.messages)
    api.close()


@pytest.mark.robustness
def test_bad_calls_are_fmi3_errors_with_a_message(fmu3, model):
    from fmpy.fmi1 import FMICallException

    api = Api(fmu3)
    with pytest.raises(FMICallException):
        api.slave.doStep(0.0, 1e-4)  # before initialization
    assert any("fmi3DoStep: illegal call sequence (the FMU is in state instantiated)" in m for m in api.messages)
    api.slave.reset()
    name = "duty[1]" if model == "SRMPlant" else "omega"
    with pytest.raises(FMICallException):
        api.slave.setFloat64([api.vr[name]], [math.nan])
    assert any(f"fmi3SetFloat64: '{name}' must be a finite number, got nan" in m for m in api.messages)
    api.slave.reset()
    with pytest.raises(FMICallException):
        api.slave.setFloat64([api.vr["time"]], [1.0])
    with pytest.raises(FMICallException):
        api.slave.enterEventMode()
    assert any("fmi3EnterEventMode: not supported (hasEventMode is false)" in m for m in api.messages)
    api.slave.reset()
    values = (ctypes.c_double * 2)()
    vrs = (ctypes.c_uint32 * 1)(0)
    status = api.slave.dll.fmi3GetFloat64(api.slave.component, vrs, 1, values, 2)
    assert status == 3 and any("2 values for 1 value references" in m for m in api.messages)
    api.close()


@pytest.mark.robustness
def test_the_controller_refuses_a_step_other_than_its_period_and_the_model_messages_name_fmi3():
    from fmpy.fmi1 import FMICallException

    api = _stepped(built(fmu3_path("DPTCController")), 2)
    with pytest.raises(FMICallException):
        api.slave.doStep(2e-4, 5e-5)
    assert any(m.startswith("fmi3DoStep:") and "Ts" in m for m in api.messages), api.messages
    api.close()
    api = Api(built(fmu3_path("SRMPlant")))
    api.slave.enterInitializationMode()
    api.slave.setFloat64([api.vr["R"]], [-1.0])
    with pytest.raises(FMICallException):
        api.slave.exitInitializationMode()
    assert any(m.startswith("fmi3ExitInitializationMode: parameter 'R'") for m in api.messages), api.messages
    api.close()


@pytest.mark.robustness
def test_instantiation_with_event_mode_or_a_wrong_token_is_refused_with_a_message(fmu3):
    from fmpy.fmi3 import FMU3Slave

    md = read_md(fmu3)
    for token, options, expected in [
        (md.guid, {"eventModeUsed": True}, "eventModeUsed = true, but this FMU has no Event Mode"),
        ("{not-it}", {}, "wrong instantiationToken '{not-it}'"),
    ]:
        messages: list[str] = []
        slave = FMU3Slave(
            guid=token,
            unzipDirectory=unpacked(fmu3),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="refused",
        )

        def log(env, status, category, message, messages=messages):
            messages.append(message.decode())

        with pytest.raises(Exception, match="Failed to instantiate"):
            slave.instantiate(logMessage=log, **options)
        assert any(expected in m for m in messages), messages
        slave.freeLibrary()


# ---------------------------------------------------------------------------------- a second importer


FMI_SIM = ROOT / "build" / "fmi-sim" / "bin" / "fmi-sim"
# what fmi-sim 0.7's description parser (the fmi-schema crate 0.8) cannot read of a valid FMI 3.0
# description: it knows no `unit`, `displayUnit`, `quantity` or `nominal` on a Float64 and spells
# BaseUnit's `A` and `K` in lower case, so it refuses every description with units; the copy it
# runs has them removed (our binaries and variables as they are)
FMI_SIM_UNREADABLE = re.compile(rb' (unit|displayUnit|quantity|nominal|relativeQuantity|unbounded)="[^"]*"')


def _fmi_sim() -> str:
    """The Rust fmi-sim (crates.io), installed by `make fmi-sim` into build/fmi-sim/, or skip."""
    found = shutil.which("fmi-sim") or (str(FMI_SIM) if FMI_SIM.is_file() else None)
    if not found:
        pytest.skip("fmi-sim (the Rust FMI 3.0 importer) is not installed: `make fmi-sim` builds it (a few minutes)")
    return found


def _readable_by_fmi_sim(fmu: Path, out: Path) -> Path:
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "modelDescription.xml":
                data = re.sub(rb"<UnitDefinitions>.*?</UnitDefinitions>", b"", data, flags=re.S)
                data = FMI_SIM_UNREADABLE.sub(b"", data)
            target.writestr(info, data)
    return out


def test_a_second_fmi3_importer_runs_each_build_as_fmpy_does(fmu3, model, tmp_path):
    from fmpy import simulate_fmu

    tool = _fmi_sim()
    start = PLANT_START if model == "SRMPlant" else {"omega": 41.9, "i[1]": 3.0, "theta": 0.1, "method": 4}
    copy = _readable_by_fmi_sim(fmu3, tmp_path / fmu3.name)
    out = tmp_path / "out.csv"
    command = [tool, "--model", str(copy), "-o", str(out), "co-simulation", "--step", "1e-4", "-f", "0.02", "-n", "0"]
    for name, value in start.items():
        command += ["--init-values", f"{name}={value}"]
    result = subprocess.run(
        command, capture_output=True, text=True, timeout=300, env={**os.environ, "RUST_BACKTRACE": "0"}
    )
    assert result.returncode == 0, result.stdout + result.stderr
    theirs = np.genfromtxt(out, delimiter=",", names=True, deletechars="")
    ours = simulate_fmu(str(fmu3), start_values=start, stop_time=0.02, output_interval=1e-4)
    assert len(theirs) == len(ours) == 201
    outputs = [v.name for v in read_md(fmu3).modelVariables if v.causality == "output"]
    for name in ["time", *outputs]:
        assert np.array_equal(theirs[name], ours[name]), name


# ---------------------------------------------------------------------------------- under wine

WINE_RUNS = {
    "SRMPlant": (
        {"pwm_mode": 0, "speed_mode": 1, "omega_set": 41.9, "duty[1]": 0.8, "duty[2]": -0.4},
        ["i[1]", "i[2]", "psi[1]", "T_e_mean", "theta", "E_in", "W_field"],
    ),
    "DPTCController": (
        {"control_mode": 0, "omega_ref": 41.9, "omega": 41.0, "i[1]": 3.0, "i[2]": 0.5, "theta": 0.1},
        ["duty[1]", "duty[2]", "duty[3]", "T_ref", "T_ref_phase[1]", "T_est"],
    ),
}
WINE_STEPS = 100


@pytest.fixture(scope="module")
def drivers(tmp_path_factory) -> dict[str, list[str]]:
    """tests/c/fmu3_steps.c built for this machine with $CC and for Windows with zig, as commands."""
    zig = build_fmu.zig_compiler()
    runner = shutil.which("wine") or shutil.which("wine64")
    if zig is None or runner is None:
        pytest.skip("zig and wine are needed to run the x86_64-windows DLLs (apt-get install wine64)")
    out = tmp_path_factory.mktemp("fmu3_steps")
    source = [ROOT / "tests" / "c" / "fmu3_steps.c"]
    native = build_fmu.compile_program(source, out / "fmu3_steps", libs=["-ldl"])
    windows = [*zig, "-target", "x86_64-windows-gnu"]
    exe = build_fmu.compile_program(source, out / "fmu3_steps.exe", flags=["-s"], libs=[], compiler=windows)
    return {"x86_64-linux": [str(native)], "x86_64-windows": [runner, str(exe)]}


def _run_steps(command: list[str], platform: str, fmu: Path, model: str, wineprefix: Path) -> np.ndarray:
    md = read_md(fmu)
    variables = {v.name: v for v in md.modelVariables}
    settings, outputs = WINE_RUNS[model]
    arguments = [
        f"{'r' if variables[name].type == 'Float64' else 'i'}{variables[name].valueReference}={value!r}"
        for name, value in settings.items()
    ] + [f"o{variables[name].valueReference}" for name in outputs]
    unzipdir = Path(unpacked(fmu))
    library = unzipdir / "binaries" / platform / f"{model}{'.dll' if 'windows' in platform else '.so'}"
    resources = unzipdir.resolve() / "resources"
    if "windows" in platform:  # the path under wine's drive Z:, which maps the Unix root
        location, resource_path = "Z:" + str(library).replace("/", "\\"), "Z:" + str(resources).replace("/", "\\")
        resource_path += "\\"
    else:
        location, resource_path = str(library), f"{resources}/"
    env = {**os.environ, "WINEPREFIX": str(wineprefix), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}
    result = subprocess.run(
        [*command, location, resource_path, md.guid, str(WINE_STEPS), "1e-4", *arguments],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    rows = np.array([[float(x) for x in line.split()] for line in result.stdout.splitlines()])
    assert rows.shape == (WINE_STEPS, 1 + len(outputs))
    return rows


@pytest.mark.slow
def test_the_windows_dll_under_wine_reproduces_the_linux_outputs(fmu3, model, drivers, tmp_path_factory):
    _binary(fmu3, model, "x86_64-windows")  # skips if the FMU has none
    prefix = tmp_path_factory.getbasetemp() / "wineprefix3"
    linux = _run_steps(drivers["x86_64-linux"], "x86_64-linux", fmu3, model, prefix)
    windows = _run_steps(drivers["x86_64-windows"], "x86_64-windows", fmu3, model, prefix)
    assert np.ptp(linux[:, 1:], axis=0).max() > 0.0, "the run did nothing to compare"
    identical = int(np.sum(windows == linux))
    print(f"{model}: x86_64-windows under wine vs x86_64-linux: {identical}/{linux.size} values bit-identical")
    np.testing.assert_array_equal(windows, linux)
