"""SSP both ways: the exported .ssp of the drive validates against the SSP 1.0.1 schemas, holds
what the scenarios set and the annotations libcosim and OMSimulator read their step from, runs in
fmpy.ssp and libcosim as `srm-cosim run` does (strict tolerance; OMSimulator: test_omsimulator.py),
comes back through `srm-cosim run --ssp` bit for bit, and a broken one is one clear error."""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from srm_cosim.drive.operating_point import table_scenario
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import default_map
from srm_cosim.interop.ssp import export_drive_ssp, read_ssp
from srm_cosim.interop.ssp_format import SSC, SSD
from srm_cosim.traces.compare import Options, compare_traces, read_trace
from srm_cosim.traces.store import REFERENCES

SCHEMAS = Path(__file__).resolve().parents[2] / "shared" / "schemas" / "ssp-1.0.1"
STOP = 0.0282  # 1.5 electrical periods at 400 rpm: every commutation, as the drive references
STRICT = Options(strict=[("*", 1e-12, 1e-12)])  # the reference traces' strict tolerance, every signal


@pytest.fixture(scope="module")
def drive_ssp(tmp_path_factory, plant_fmu, controller_fmu) -> Path:
    path, _ = export_drive_ssp(tmp_path_factory.mktemp("ssp") / "drive.ssp", default_map(plant_fmu, controller_fmu))
    return path


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "srm_cosim.cli", *args], capture_output=True, text=True, timeout=300)


def reference_signals(fmu: str) -> list[str]:
    """The signals the drive references keep for an FMU (states, statistics, decisions)."""
    return [n for n in read_trace(REFERENCES / "drive" / "dptc_400rpm" / f"{fmu}_ref.csv") if n != "time"]


def strict_report(ours: dict[str, np.ndarray], theirs: dict[str, np.ndarray], label: str):
    """Compares `theirs` with our run on the drive references' signals, strict."""
    names = [n for fmu in ("plant", "controller") for n in reference_signals(fmu) if n in ours and n in theirs]
    report = compare_traces(theirs, ours, STRICT, "strict", names, label)
    return report


# ---------------------------------------------------------------------------------- content
def test_the_archive_validates_against_the_ssp_schemas(drive_ssp):
    if not SCHEMAS.is_dir():
        pytest.skip(f"SSP 1.0.1 schemas not found at {SCHEMAS} (shared/schemas beside the clone)")
    ssd = etree.XMLSchema(etree.parse(str(SCHEMAS / "SystemStructureDescription.xsd")))
    ssv = etree.XMLSchema(etree.parse(str(SCHEMAS / "SystemStructureParameterValues.xsd")))
    with zipfile.ZipFile(drive_ssp) as archive:
        files = [n for n in archive.namelist() if n.endswith((".ssd", ".ssv"))]
        assert len(files) == 1 + 12
        for name in files:
            schema = ssd if name.endswith(".ssd") else ssv
            document = etree.parse(io.BytesIO(archive.read(name)))
            assert schema.validate(document), f"{name}: {schema.error_log}"


def test_the_archive_holds_the_fmus_the_wiring_and_a_set_per_table_point(drive_ssp, plant_fmu, controller_fmu):
    with zipfile.ZipFile(drive_ssp) as archive:
        assert archive.read("resources/SRMPlant.fmu") == plant_fmu.read_bytes()
        assert archive.read("resources/DPTCController.fmu") == controller_fmu.read_bytes()
        root = etree.parse(io.BytesIO(archive.read("SystemStructure.ssd"))).getroot()
    ns = {"ssd": SSD, "ssc": SSC}
    wired = {
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in root.iterfind(".//ssd:Connection", ns)
    }
    expected = {("plant", f"i_sense[{p}]", "controller", f"i[{p}]") for p in (1, 2, 3)}
    expected |= {("plant", "theta", "controller", "theta"), ("plant", "omega", "controller", "omega")}
    expected |= {("controller", f"duty[{p}]", "plant", f"duty[{p}]") for p in (1, 2, 3)}
    assert wired == expected
    experiment = root.find("ssd:DefaultExperiment", ns)
    assert float(experiment.get("startTime")) == 0.0
    assert float(experiment.get("stopTime")) == pytest.approx(0.2250, abs=1e-12)  # 12 periods of 18.75 ms
    system = read_ssp(drive_ssp)
    assert system.step_size == 1e-4
    methods = ("ditc", "fcs-mptc", "pwm-ditc", "dptc")
    assert system.parameter_sets == sorted(f"{m}_{rpm}rpm" for m in methods for rpm in (200, 400, 800))
    # what the scenario gives each FMU, computed here from the drive's data: 400 rpm, 5 N.m, B = 0.005
    omega = 400 * 2 * math.pi / 60
    assert system.values["plant"] == pytest.approx(
        {"pwm_mode": 1, "speed_mode": 0, "omega_0": omega, "omega_set": omega, "T_load": 5.0}, rel=1e-15
    )
    assert system.values["controller"] == pytest.approx(
        {"method": 4, "control_mode": 0, "T_ref_0": 5.0 + 0.005 * omega, "omega_ref": omega, "T_ref_in": 0.0},
        rel=1e-15,
    )
    ditc = read_ssp(drive_ssp, "ditc_800rpm").values
    assert ditc["controller"]["method"] == 1
    assert ditc["plant"]["omega_0"] == ditc["controller"]["omega_ref"] == pytest.approx(800 * 2 * math.pi / 60)


def as_written(element) -> str:
    """An element's name as a prefix-literal XML reader (pugixml, OMSimulator's) sees it."""
    return f"{element.prefix}:{etree.QName(element).localname}" if element.prefix else etree.QName(element).localname


def first_child(element, name: str):
    """The first child of that written name, as pugixml's child(name) finds it (None when absent)."""
    return next((c for c in element if isinstance(c.tag, str) and as_written(c) == name), None)


def test_the_ssd_carries_omsimulators_system_annotation_as_its_importer_reads_it(drive_ssp):
    # What OMSimulator's SSD import (src/OMSimulatorLib: Model::importFromSnapshot, getSystemType,
    # SystemWC::importFromSSD_SimulationInformation) reads, by written names and first children:
    # version 1.0; the System's first ssd:Annotations, its first ssc:Annotation of type
    # org.openmodelica, oms:Annotations, oms:SimulationInformation, oms:FixedStepMaster with the
    # solver "oms-ma" as description (a weakly coupled system) and stepSize.
    with zipfile.ZipFile(drive_ssp) as archive:
        root = etree.parse(io.BytesIO(archive.read("SystemStructure.ssd"))).getroot()
    assert as_written(root) == "ssd:SystemStructureDescription" and root.get("version") == "1.0"
    system = first_child(root, "ssd:System")
    annotation = first_child(first_child(system, "ssd:Annotations"), "ssc:Annotation")
    assert annotation.get("type") == "org.openmodelica"
    information = first_child(first_child(annotation, "oms:Annotations"), "oms:SimulationInformation")
    master = first_child(information, "oms:FixedStepMaster")
    assert master.get("description") == "oms-ma"
    osp = root.find(".//{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm")
    assert float(master.get("stepSize")) == float(osp.get("baseStepSize")) == 1e-4
    assert float(master.get("relativeTolerance")) > 0.0  # handed to fmi2SetupExperiment
    # its fixed-step master adds the step to its time and steps to stopTime when the sum falls
    # short: the stopTime written ends that clock on a full step, 12 periods of 18.75 ms
    experiment = first_child(root, "ssd:DefaultExperiment")
    stop, time, steps = float(experiment.get("stopTime")), 0.0, []
    while time < stop:
        step_end = min(time + 1e-4, stop)
        steps.append(step_end - time)
        time = step_end
    assert len(steps) == 2250 and min(steps) > 1e-4 * (1 - 1e-9)
    assert read_ssp(drive_ssp).stop_time == stop  # and ours runs the same 2250 steps (round(stop / h))


def with_steps(source: Path, target: Path, osp: str | None, oms: str | None) -> Path:
    """A copy of the archive whose libcosim and OMSimulator steps are changed (None: left out)."""

    def change(name: str, data: bytes) -> bytes:
        if name != "SystemStructure.ssd":
            return data
        root = etree.parse(io.BytesIO(data)).getroot()
        for tag, attribute, value in (
            ("{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm", "baseStepSize", osp),
            ("{https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd}FixedStepMaster",
             "stepSize", oms),
        ):  # fmt: skip
            element = root.find(f".//{tag}")
            if value is None:
                annotations = element.getparent()
                while annotations.tag != f"{{{SSD}}}Annotations":
                    annotations = annotations.getparent()
                annotations.getparent().remove(annotations)
            else:
                element.set(attribute, value)
        return etree.tostring(root, xml_declaration=True, encoding="UTF-8")

    return rewritten(source, target, change)


def test_our_reader_takes_the_step_from_either_annotation(drive_ssp, tmp_path):
    only_oms = with_steps(drive_ssp, tmp_path / "oms.ssp", None, "0.0001")
    assert read_ssp(only_oms).step_size == 1e-4
    only_osp = with_steps(drive_ssp, tmp_path / "osp.ssp", "0.0001", None)
    assert read_ssp(only_osp).step_size == 1e-4
    proc = cli("run", "--ssp", str(with_steps(drive_ssp, tmp_path / "both.ssp", "0.0001", "0.001")), "--quiet")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "the libcosim step (osp:FixedStepAlgorithm baseStepSize 0.0001) differs from the OMSimulator step" in (
        proc.stderr
    )


# ---------------------------------------------------------------------------------- importers
def our_run(method: int, rpm: float, stop: float = STOP) -> dict[str, np.ndarray]:
    run = run_drive(table_scenario(method, rpm, stop), progress=False)
    return {"time": run.result.time, **run.result.signals["plant"], **run.result.signals["controller"]}


@pytest.mark.parametrize("name, method, rpm", [("dptc_400rpm", 4, 400.0), ("ditc_800rpm", 1, 800.0)])
def test_fmpy_ssp_runs_the_archive_as_our_master_does(drive_ssp, name, method, rpm):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv

    # fmpy.ssp reads none of the SSD's bindings: the set is passed, as the archive's .ssv
    pset = read_ssv(str(drive_ssp), resource=f"resources/parameters/{name}.ssv")
    rows = simulate_ssp(str(drive_ssp), stop_time=STOP, step_size=1e-4, parameter_set=pset)
    ours = our_run(method, rpm)
    # fmpy stamps a row with the time the step started, its values are those at its end; and
    # its accumulated clock (time += h) takes one step past the stop time
    n = len(ours["time"]) - 1
    assert len(rows) == n + 1
    assert np.allclose(rows["time"][:n], ours["time"][:n], rtol=0, atol=1e-15)
    theirs = {"time": ours["time"][1:]}
    for label in rows.dtype.names[1:]:
        theirs[label.split(".", 1)[1]] = rows[label][:n].astype(float)
    shifted = {k: v[1:] for k, v in ours.items()}
    # fmpy starts every connector at 0.0, not at the outputs after initialization: in the first
    # step the controller sees omega = 0 instead of omega_0, so its speed PI asks for more than
    # T_max (Kp * 400 rpm = 56 N.m) and T_ref is clamped to T_max = 12 N.m. The duties are the
    # same (the incoming phase is driven at full voltage at the operating point's first sample
    # either way) and conditional integration keeps the integrator at T_ref_0, so from the
    # second step on the runs are the same; the first step matches in every other signal.
    assert theirs["T_ref"][0] == 12.0 and shifted["T_ref"][0] < 12.0
    first = {k: v[:1] for k, v in theirs.items() if k != "T_ref"}
    assert strict_report({k: v[:1] for k, v in shifted.items()}, first, f"fmpy.ssp {name}, step 1").passed
    report = strict_report({k: v[1:] for k, v in shifted.items()}, {k: v[1:] for k, v in theirs.items()}, name)
    print(f"\nfmpy.ssp {name}: worst {max(s.max_abs for s in report.signals):.2g} abs")
    assert report.passed, [(s.name, s.max_abs) for s in report.failed]


def test_libcosim_runs_the_archive_as_our_master_does(drive_ssp, tmp_path):
    out = tmp_path / "libcosim.json"
    script = Path(__file__).resolve().parent / "libcosim_ssp_run.py"
    proc = subprocess.run(
        [sys.executable, str(script), "ssp", str(drive_ssp), str(STOP), str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert proc.returncode == 0, proc.stderr
    assert "error" not in proc.stderr.lower(), proc.stderr
    report = json.loads(out.read_text())
    assert report["current_time_ns"] == round(STOP * 1e9)
    ours = our_run(4, 400.0)  # libcosim applies the first (here the only) binding: dptc_400rpm
    theirs = {}
    for fmu in ("plant", "controller"):
        signals = report["slaves"][fmu]
        # libcosim's samples start after the first step, stamped with its end (integer ns)
        assert signals["time_ns"] == [k * 100_000 for k in range(1, len(ours["time"]))]
        theirs.update({k: np.array(v, dtype=float) for k, v in signals.items() if k != "time_ns"})
    theirs["time"] = ours["time"][1:]
    shifted = {k: v[1:] for k, v in ours.items()}
    result = strict_report(shifted, theirs, "libcosim")
    print(f"\nlibcosim: worst {max(s.max_abs for s in result.signals):.2g} abs")
    assert result.passed, [(s.name, s.max_abs) for s in result.failed]


# ---------------------------------------------------------------------------------- run --ssp
@pytest.mark.parametrize(
    "ssp_args, run_args",
    [([], []), (["--parameter-set", "ditc_800rpm"], ["--method", "ditc", "--speed", "800"])],
)
def test_run_ssp_equals_run_bit_for_bit(drive_ssp, tmp_path, plant_fmu, controller_fmu, ssp_args, run_args):
    common = ["--quiet", "--no-plot", "--stop-time", str(STOP)]
    via_ssp = cli("run", "--ssp", str(drive_ssp), *ssp_args, *common, "--output", str(tmp_path / "ssp"))
    assert via_ssp.returncode == 0, via_ssp.stderr
    direct = cli(
        "run", "--plant", str(plant_fmu), "--controller", str(controller_fmu), *run_args, *common,
        "--output", str(tmp_path / "run"),
    )  # fmt: skip
    assert direct.returncode == 0, direct.stderr
    for name in ("plant.csv", "controller.csv"):
        assert (tmp_path / "ssp" / name).read_bytes() == (tmp_path / "run" / name).read_bytes(), name


# ---------------------------------------------------------------------------------- bad archives
def rewritten(source: Path, target: Path, change) -> Path:
    """A copy of the archive with change(name, data) -> data or None (left out) per member."""
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for info in old.infolist():
            data = change(info.filename, old.read(info.filename))
            if data is not None:
                new.writestr(info, data)
    return target


def undeclared_connector(name: str, data: bytes) -> bytes:
    if name != "SystemStructure.ssd":
        return data
    return data.replace(b'startConnector="i_sense[3]"', b'startConnector="i_sense[4]"', 1)


def missing_fmu(name: str, data: bytes) -> bytes | None:
    return None if name == "resources/SRMPlant.fmu" else data


def bad_value(name: str, data: bytes) -> bytes:
    if name != "SystemStructure.ssd":
        return data
    # schema-valid (a Real), but not a value of the Integer it sets
    return data.replace(b'<ssv:Integer value="4"/>', b'<ssv:Real value="2.5"/>', 1)


@pytest.mark.robustness
@pytest.mark.parametrize(
    "change, message",
    [
        (
            undeclared_connector,
            "connection plant.i_sense[4] -> controller.i[3]: component 'plant' declares no connector 'i_sense[4]'",
        ),
        (missing_fmu, "component 'plant': its FMU 'resources/SRMPlant.fmu' is not in the archive"),
        (bad_value, "parameter set 'dptc_400rpm': controller.method: expected a whole number (Integer), got '2.5'"),
    ],
)
def test_a_broken_ssp_is_one_clear_error(drive_ssp, tmp_path, change, message):
    broken = rewritten(drive_ssp, tmp_path / "broken.ssp", change)
    proc = cli("run", "--ssp", str(broken), "--quiet", "--no-plot", "--output", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()], proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.robustness
@pytest.mark.parametrize(
    "args, message",
    [
        (["--parameter-set", "dptc_1000rpm"], "--parameter-set dptc_1000rpm: "),
        (["--speed", "800"], "--speed cannot be given with --ssp"),
        (["--method", "ditc"], "--method cannot be given with --ssp"),
    ],
)
def test_run_ssp_option_errors_are_one_line(drive_ssp, tmp_path, args, message):
    proc = cli("run", "--ssp", str(drive_ssp), *args, "--quiet", "--no-plot", "--output", str(tmp_path))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()], proc.stderr
    assert message in proc.stderr


def test_export_ssp_command_writes_the_archive(tmp_path, plant_fmu, controller_fmu):
    out = tmp_path / "d.ssp"
    proc = cli(
        "export-ssp", str(out), "--plant", str(plant_fmu), "--controller", str(controller_fmu), "--method", "ditc"
    )
    assert proc.returncode == 0, proc.stderr
    system = read_ssp(out)
    assert system.parameter_sets == ["ditc_200rpm", "ditc_400rpm", "ditc_800rpm"]
    assert system.values["controller"]["method"] == 1  # the SSD binds the first method at 400 rpm


@pytest.mark.parametrize("cache", ["on", "off"])
def test_run_ssp_leaves_no_temporary_folder_and_names_the_archive(drive_ssp, tmp_path, cache):
    """Issue 22, item 2: every `run --ssp` left a 3.2 MB srm_cosim_ssp_* folder in the temporary
    folder and named it as the FMUs' location. Now the SSP's FMUs are an entry of the extraction
    cache (bounded with the FMUs'; with the cache off, a folder removed at exit): the temporary
    folder holds as many folders after the runs as before, and the header names the archive."""
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    env = {
        **os.environ,
        "TMPDIR": str(temporary),
        "SRM_COSIM_CACHE": str(tmp_path / "cache") if cache == "on" else "off",
    }
    for _ in range(2):
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "srm_cosim.cli",
                "run",
                "--ssp",
                str(drive_ssp),
                "--stop-time",
                "0.01",
                "--no-plot",
                "--quiet",
                "--output",
                str(tmp_path / "out"),
            ],
            capture_output=True,
            text=True,
            env=env,
            cwd=tmp_path,
        )
        assert done.returncode == 0, done.stderr
        assert f"plant SRMPlant ({drive_ssp}:resources/SRMPlant.fmu)" in done.stdout, done.stdout
        assert str(temporary) not in done.stdout + done.stderr
    assert list(temporary.iterdir()) == []
    if cache == "on":
        entries = [p.name for p in (tmp_path / "cache" / "fmu").iterdir() if p.name.endswith("-ssp")]
        assert len(entries) == 1  # one entry for the archive, reused by the second run
