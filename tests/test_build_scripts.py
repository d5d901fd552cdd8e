"""The build scripts: gen_model_vars follows the model description (the single source of truth)
and refuses one whose value references, ModelStructure or names would make the C tables wrong;
build_fmu regenerates machine data when the code that writes it changes, dates its archives, finds
its compilers (skipping, and saying so, a platform whose compiler is missing) and writes universal
Mach-O files as lipo does."""

from __future__ import annotations

import importlib.util
import os
import re
import struct
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "build_scripts"))
import build_fmu  # noqa: E402
import gen_model_vars  # noqa: E402

PLANT_XML = ROOT / "modelDescription" / "SRMPlant.xml"
SOURCE = PLANT_XML.read_text()


def generate(tmp_path: Path, text: str) -> None:
    xml = tmp_path / "Model.xml"
    xml.write_text(text)
    gen_model_vars.generate(xml, tmp_path / "gen")


def c_name(name: str) -> str:
    """`duty[1]` -> `duty_1`: the C spelling of a variable name."""
    return re.sub(r"[^A-Za-z0-9_]", "_", name).strip("_")


def test_the_plant_description_generates_tables_matching_its_variables(tmp_path):
    generate(tmp_path, SOURCE)
    header = (tmp_path / "gen" / "model_vars.h").read_text()
    # expectations read from the XML itself, so adding a variable does not break the test
    root = ET.fromstring(SOURCE)
    reals = sorted(
        (int(v.get("valueReference")), v.get("name")) for v in root.find("ModelVariables") if v.find("Real") is not None
    )
    assert [vr for vr, _ in reals] == list(range(len(reals)))
    assert f"#define N_REAL {len(reals)}\n" in header
    (first_vr, first), (last_vr, last) = reals[0], reals[-1]
    assert f"    V_{c_name(first)} = {first_vr},\n" in header
    assert f"    V_{c_name(last)} = {last_vr},\n}};" in header  # the last Real slot closes the enum
    assert f'#define MODEL_GUID "{root.get("guid")}"' in header


@pytest.mark.parametrize(
    "change, message",
    [
        (
            ('valueReference="3" causality="input"', 'valueReference="99" causality="input"'),
            "Real value references must be dense from 0",
        ),
        (('<Unknown index="6" dependencies=""/>', ""), "ModelStructure/Outputs must list the output indices"),
        (('name="T_load"', 'name="duty_1"'), "map to the same C name 'duty_1'"),
        (('<Real unit="V" start="300"/>', '<Real unit="V" start="inf"/>'), "start value of 'U_dc' must be finite"),
    ],
)
def test_a_faulty_description_is_refused_with_the_reason(tmp_path, change, message):
    old, new = change
    assert old in SOURCE
    with pytest.raises(gen_model_vars.ModelDescriptionError, match=message):
        generate(tmp_path, SOURCE.replace(old, new, 1))


def test_machine_data_depends_on_every_module_that_writes_it():
    writers = build_fmu.data_writers()
    assert build_fmu.GENERATOR in writers
    assert ROOT / "python_harness" / "srm_cosim" / "machine" / "data.py" in writers
    assert all(ROOT in path.parents for path in writers)  # project code only, not numpy


def test_machine_data_is_regenerated_only_when_what_writes_it_changes(tmp_path):
    data = build_fmu.machine_data("coarse", tmp_path)
    stamp = data.with_name(data.name + ".inputs")
    written = data.stat().st_mtime_ns
    assert build_fmu.machine_data("coarse", tmp_path) == data and data.stat().st_mtime_ns == written
    # a stamp from other generator code (as after an edit of srm_cosim/machine_data.py) is stale
    stamp.write_text("0" * 64 + "\n")
    build_fmu.machine_data("coarse", tmp_path)
    assert data.stat().st_mtime_ns != written
    assert stamp.read_text().split()[0] == build_fmu.data_digest(build_fmu.data_writers(), ["--grid", "coarse"])
    # other arguments are other data
    assert build_fmu.data_digest(build_fmu.data_writers(), ["--grid", "fine"]) != stamp.read_text().split()[0]


def test_archive_dates_follow_source_date_epoch(monkeypatch):
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    assert build_fmu.zip_date_time() == (1980, 1, 1, 0, 0, 0)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    assert build_fmu.zip_date_time() == (2023, 11, 14, 22, 13, 20)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")  # before zip's epoch: clamped
    assert build_fmu.zip_date_time() == (1980, 1, 1, 0, 0, 0)


def test_the_compiler_comes_from_cc(monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    assert build_fmu.c_compiler() == ["gcc"]
    monkeypatch.setenv("CC", "ccache gcc-12")
    assert build_fmu.c_compiler() == ["ccache", "gcc-12"]


def test_zig_comes_from_zig_or_the_ziglang_package(monkeypatch):
    monkeypatch.setenv("ZIG", f"{sys.executable} -m ziglang")
    assert build_fmu.zig_compiler() == [sys.executable, "-m", "ziglang", "cc"]
    monkeypatch.setenv("ZIG", "/nonexistent/zig")
    assert build_fmu.zig_compiler() is None
    assert "/nonexistent/zig" in build_fmu.missing_compiler(build_fmu.TARGETS["win64"])
    monkeypatch.delenv("ZIG")
    if importlib.util.find_spec("ziglang") is not None:  # the build extra
        zig = build_fmu.zig_compiler()
        assert zig is not None and Path(zig[0]).name == "zig" and zig[1] == "cc"


def test_a_platform_without_its_compiler_is_skipped_and_said_so(tmp_path):
    env = {**os.environ, "ZIG": "/nonexistent/zig"}
    command = [sys.executable, str(ROOT / "build_scripts" / "build_fmu.py"), "Probe", "--targets", "all"]
    result = subprocess.run(
        [*command, "--build-dir", str(tmp_path / "build"), "--out-dir", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert result.returncode == 0, result.stderr
    assert "(linux64)" in result.stdout
    for platform in ("win64", "darwin64"):
        assert f"Probe: skipped {platform}: zig ($ZIG='/nonexistent/zig') was not found" in result.stdout
    assert build_fmu.platforms_of(tmp_path / "Probe.fmu") == ["linux64"]


def thin_macho(cputype: int, cpusubtype: int, size: int) -> bytes:
    return struct.pack("<IiI", 0xFEEDFACF, cputype, cpusubtype) + bytes(range(256)) * (size // 256)


def test_universal_macho_lists_each_slice_aligned_as_lipo_does(tmp_path):
    slices = [thin_macho(0x01000007, 3, 5000), thin_macho(0x0100000C, 0, 70000)]  # x86_64, arm64
    paths = []
    for k, data in enumerate(slices):
        paths.append(tmp_path / f"slice{k}")
        paths[-1].write_bytes(data)
    fat = build_fmu.universal_macho(paths, tmp_path / "fat").read_bytes()
    assert struct.unpack_from(">II", fat) == (0xCAFEBABE, 2)
    for k, data in enumerate(slices):
        cputype, cpusubtype, offset, size, align = struct.unpack_from(">iIIII", fat, 8 + 20 * k)
        assert (cputype, cpusubtype) == struct.unpack_from("<iI", data, 4)
        assert offset % (1 << align) == 0 and align == 14
        assert fat[offset : offset + size] == data
    assert len(fat) == offset + size  # the last slice is not padded
    (tmp_path / "elf").write_bytes(b"\x7fELF" + bytes(60))
    with pytest.raises(SystemExit, match="not a 64-bit Mach-O"):
        build_fmu.universal_macho([tmp_path / "elf"], tmp_path / "bad")
