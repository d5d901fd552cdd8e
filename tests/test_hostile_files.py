"""Archives and files from others (issue 24, item 4): a hostile FMU, SSP, connection map or
machine-data file is refused with one line naming the file (and the entry) and what is expected,
exit 2 from the command line, and nothing is written outside the run's output folder and the
extraction cache (docs/robustness.md, the threat model). Each archive is built here with zipfile."""

from __future__ import annotations

import io
import os
import re
import shutil
import stat
import struct
import subprocess
import sys
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest

from srm_cosim.cosim.connections import MapError, load_map
from srm_cosim.drive.scenario import default_map
from srm_cosim.fmi import archive as archive_checks
from srm_cosim.fmi.archive import ArchiveError, check_archive, safe_root
from srm_cosim.fmi.cache import cached_extraction, temporary_extraction
from srm_cosim.fmi.fmu import unpacked
from srm_cosim.interop.ssp import export_drive_ssp
from srm_cosim.machine import data as machine_data
from srm_cosim.machine.data import MachineDataError

PACKAGE = Path(__file__).resolve().parents[1] / "python_harness"
EXPECTED = ("in", "out", "cache", "tmp", "work")  # what a run may leave in tmp_path (work/ stays empty)
Entry = tuple["zipfile.ZipInfo | str", bytes]

pytestmark = pytest.mark.robustness


# ---------------------------------------------------------------------------------- helpers
@pytest.fixture
def place(tmp_path: Path) -> Path:
    """tmp_path with the folders a run may use: in/ (the hostile files), out/, cache/, tmp/, work/."""
    for name in EXPECTED:
        (tmp_path / name).mkdir()
    return tmp_path


def cli(place: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    """`srm-cosim ARGS` run in place/work, with the cache in place/cache and TMPDIR place/tmp."""
    environment = {
        **os.environ,
        "PYTHONPATH": str(PACKAGE),
        "SRM_COSIM_CACHE": str(place / "cache"),
        "TMPDIR": str(place / "tmp"),
        **env,
    }
    return subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=place / "work",
        env=environment,
    )


def refused(proc: subprocess.CompletedProcess, pattern: str) -> None:
    """Exit 2 with one line on stderr that matches `pattern` (a regular expression) in full."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert re.fullmatch(pattern, lines[0]), lines[0]


def nothing_written_outside(place: Path, extracted: bool = False) -> None:
    """No file in place outside in/, out/ and cache/ (none in work/ nor tmp/), no evil.txt anywhere
    but in/, and (unless `extracted`) no file in the cache: the archive was refused before."""
    stray = [p for p in place.rglob("*") if p.is_file() and p.relative_to(place).parts[0] not in ("in", "out", "cache")]
    assert stray == []
    assert [p for p in place.rglob("evil.txt") if p.relative_to(place).parts[0] != "in"] == []
    assert not (place.parent / "evil.txt").exists()
    if not extracted:
        assert [p for p in (place / "cache").rglob("*") if p.is_file()] == []


def copy_with(source: Path, target: Path, extra: list[Entry], change: Callable[[str, bytes], bytes] | None = None):
    """A copy of an archive, each member through change(name, data), then the extra entries."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns of the duplicate names we write on purpose
        with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as new:
            for info in old.infolist():
                data = old.read(info.filename)
                new.writestr(info, change(info.filename, data) if change else data)
            for name, data in extra:
                new.writestr(name, data, zipfile.ZIP_DEFLATED)
    return target


def symlink(name: str, target: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.create_system = 3  # Unix: the mode is in the high 16 bits of the external attributes
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    return info


def absolute_entry(place: Path) -> str:
    return str(place / "evil.txt")  # a leading '/': zipfile keeps it in the name as written


def with_doctype(doctype: bytes) -> Callable[[bytes], bytes]:
    def change(data: bytes) -> bytes:
        declaration = data.index(b"?>") + 2
        return data[:declaration] + b"\n" + doctype + data[declaration:]

    return change


def nested(levels: int) -> Callable[[bytes], bytes]:
    def change(data: bytes) -> bytes:
        end = data.rindex(b"</")
        return data[:end] + b"<Annotation>" * levels + b"</Annotation>" * levels + data[end:]

    return change


EXTERNAL_ENTITY = b'<!DOCTYPE root [<!ENTITY secret SYSTEM "file:///etc/passwd">]>'
BILLION_LAUGHS = (
    b'<!DOCTYPE root [<!ENTITY lol "lol">'
    + b"".join(b'<!ENTITY lol%d "%s">' % (k, (b"&lol%d;" % (k - 1) if k > 1 else b"&lol;") * 10) for k in range(1, 10))
    + b"]>"
)
DTD = r"declares a DTD \(<!DOCTYPE \.\.\.>\), which may define entities; expected none \(FMI and SSP use none\)"
DEEP = r"elements nested deeper than 64 levels; expected a flat FMI or SSP file"


# ---------------------------------------------------------------------------------- FMUs: the zip
def fmu_cases(place: Path) -> dict[str, tuple[list[Entry], str]]:
    return {
        "zip slip": (
            [("../../../evil.txt", b"x")],
            r"entry '\.\./\.\./\.\./evil\.txt' leaves the archive's folder \('\.\.'\); "
            "expected a path inside the archive",
        ),
        "absolute path": (
            [(absolute_entry(place), b"x")],
            rf"entry '{re.escape(absolute_entry(place))}' is an absolute path; "
            "expected a path relative to the archive's root",
        ),
        "drive letter": (
            [("C:/evil.txt", b"x")],
            r"entry 'C:/evil\.txt' has a drive letter or a backslash; expected a relative path with forward slashes",
        ),
        "symbolic link": (
            [(symlink("resources/evil.txt", str(place / "evil.txt")), str(place / "evil.txt").encode())],
            r"entry 'resources/evil\.txt' is a symbolic link; expected regular files and folders only",
        ),
        "duplicate name": (
            [("modelDescription.xml", b"<fmiModelDescription/>")],
            r"entry 'modelDescription\.xml' appears twice; expected each entry once",
        ),
        "same name in another case": (
            [("resources/Machine_data.txt", b"x")],
            r"entry 'resources/Machine_data\.txt' names the same file as 'resources/machine_data\.txt'; "
            "expected each entry once",
        ),
        "a compression bomb": (
            [("resources/zeros.bin", bytes(8 << 20))],
            r"entry 'resources/zeros\.bin' is compressed \d+:1, more than the 100:1 an entry may "
            r"\(SRM_COSIM_MAX_ZIP_RATIO\)",
        ),
    }


CASES = list(fmu_cases(Path("/x")))


@pytest.mark.parametrize("case", CASES)
def test_a_hostile_fmu_is_refused_by_info_before_anything_is_extracted(place, plant_fmu, case):
    extra, message = fmu_cases(place)[case]
    fmu = copy_with(plant_fmu, place / "in" / "hostile.fmu", extra)
    refused(cli(place, "info", str(fmu)), rf"srm-cosim: FMU '{re.escape(str(fmu))}': {message}")
    nothing_written_outside(place)


@pytest.mark.parametrize("case", ["zip slip", "absolute path", "symbolic link"])
def test_a_hostile_fmu_in_a_map_is_refused_by_run(place, plant_fmu, controller_fmu, case):
    extra, message = fmu_cases(place)[case]
    fmu = copy_with(plant_fmu, place / "in" / "hostile.fmu", extra)
    cmap = place / "in" / "map.toml"
    cmap.write_text(
        default_map_toml(fmu, controller_fmu, (plant_fmu, controller_fmu)),
    )
    proc = cli(place, "run", "--connections", str(cmap), "--no-plot", "--quiet", "--output", str(place / "out"))
    refused(proc, rf"srm-cosim: FMU '{re.escape(str(fmu))}': {message}")
    nothing_written_outside(place)


@pytest.mark.parametrize(
    "command",
    [
        ["run", "--no-plot", "--quiet", "--output", "{out}", "--plant", "{fmu}"],
        ["export-ssp", "{out}/drive.ssp", "--plant", "{fmu}"],
        ["export-fmu", "{out}/drive.fmu", "--plant", "{fmu}"],
    ],
    ids=lambda command: command[0],
)
def test_a_hostile_plant_is_refused_by_every_command_that_opens_it(place, plant_fmu, command):
    extra, message = fmu_cases(place)["absolute path"]
    fmu = copy_with(plant_fmu, place / "in" / "hostile.fmu", extra)
    args = [a.replace("{out}", str(place / "out")).replace("{fmu}", str(fmu)) for a in command]
    refused(cli(place, *args), rf"srm-cosim: FMU '{re.escape(str(fmu))}': {message}")
    assert list((place / "out").iterdir()) == []
    nothing_written_outside(place)


def default_map_toml(plant: Path, controller: Path, wiring: tuple[Path, Path]) -> str:
    """The default drive as a map file with these FMUs' paths, wired as our FMUs `wiring` are."""
    cmap = default_map(*wiring)
    paths = {"plant": plant, "controller": controller}
    lines = [f'[fmus.{name}]\npath = "{paths[name]}"' for name in cmap.fmus]
    lines.append("[connections]")
    lines += [f'"{c.source_fmu}.{c.source}" = "{c.target_fmu}.{c.target}"' for c in cmap.connections]
    return "\n".join(lines) + "\n"


def test_a_hostile_fmu_of_a_recorded_case_is_refused_by_verify(place, plant_fmu, controller_fmu):
    """`verify --references DIR` opens the FMUs the cases' maps name: a case recorded on our plant,
    the plant then swapped for a zip slip, is refused before anything is extracted."""
    plant = place / "in" / "plant.fmu"
    shutil.copy(plant_fmu, plant)
    cmap = place / "in" / "map.toml"
    cmap.write_text(default_map_toml(plant, controller_fmu, (plant_fmu, controller_fmu)))
    refs = place / "out" / "refs"
    recorded = cli(place, "reference", "--record", "swapped", "--output", str(refs), "--connections", str(cmap),
                   "--stop-time", "0.002")  # fmt: skip
    assert recorded.returncode == 0, recorded.stderr
    shutil.rmtree(place / "cache")  # what follows must extract nothing
    (place / "cache").mkdir()
    copy_with(plant_fmu, plant, [("../../../evil.txt", b"x")])
    proc = cli(place, "verify", "--references", str(refs))
    refused(proc, r"srm-cosim: .*FMU '.*plant\.fmu': entry '\.\./\.\./\.\./evil\.txt' leaves the archive's folder .*")
    nothing_written_outside(place)


def lying_about_its_size(path: Path, name: str, declared: int) -> Path:
    """The archive with `name`'s uncompressed size written as `declared` in both of its headers."""
    data = bytearray(path.read_bytes())
    encoded = name.encode()
    for signature, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        name_at = {b"PK\x03\x04": 30, b"PK\x01\x02": 46}[signature]
        start = data.find(signature)
        while data[start + name_at : start + name_at + len(encoded)] != encoded:
            start = data.find(signature, start + 1)
        data[start + offset : start + offset + 4] = struct.pack("<I", declared)
    path.write_bytes(bytes(data))
    return path


def test_a_bomb_that_lies_about_its_size_unpacks_no_more_than_it_declares(place, plant_fmu, controller_fmu):
    """The limits are judged on the declared sizes; zipfile holds each entry to its declared size
    and CRC, so an entry declaring 100 bytes that inflates to 64 MB writes 100 bytes into the
    cache's temporary folder, fails its CRC, and the run is refused."""
    fmu = copy_with(plant_fmu, place / "in" / "liar.fmu", [("resources/zeros.bin", bytes(64 << 20))])
    lying_about_its_size(fmu, "resources/zeros.bin", 100)
    cmap = place / "in" / "map.toml"
    cmap.write_text(default_map_toml(fmu, controller_fmu, (plant_fmu, controller_fmu)))
    proc = cli(place, "run", "--connections", str(cmap), "--no-plot", "--quiet", "--output", str(place / "out"))
    refused(
        proc, rf"srm-cosim: FMU '{re.escape(str(fmu))}' cannot be extracted: Bad CRC-32 for file 'resources/zeros\.bin'"
    )
    nothing_written_outside(place)


@pytest.mark.parametrize("cache", ["on", "off"])
def test_every_extraction_checks_the_archive_first(place, plant_fmu, cache, monkeypatch):
    """The extraction paths themselves refuse (not only model_description before them): the
    cache's entries and a process's own temporary folder."""
    monkeypatch.setenv("SRM_COSIM_CACHE", str(place / "cache") if cache == "on" else "off")
    monkeypatch.setenv("TMPDIR", str(place / "tmp"))
    fmu = copy_with(plant_fmu, place / "in" / "slip.fmu", [("../../../../evil.txt", b"x")])
    extract = cached_extraction if cache == "on" else temporary_extraction
    with pytest.raises(ArchiveError, match=r"^FMU '.*slip\.fmu': entry '\.\./\.\./\.\./\.\./evil\.txt' leaves"):
        extract(fmu)
    with pytest.raises(ArchiveError, match="leaves the archive's folder"):
        unpacked(fmu)
    nothing_written_outside(place)


@pytest.mark.parametrize(
    "variable, value, extra, message",
    [
        (
            "SRM_COSIM_MAX_ENTRY_MB",
            "3",  # our plant's largest entry is 2.3 MB
            [("resources/zeros.bin", bytes(4 << 20))],
            r"entry 'resources/zeros\.bin' unpacks to 4\.0 MB, more than the 3 MB one entry may "
            r"\(SRM_COSIM_MAX_ENTRY_MB\)",
        ),
        (
            "SRM_COSIM_MAX_UNZIPPED_MB",
            "4",
            [],
            r"unpacks to \d+\.\d MB, more than the 4 MB an archive may \(SRM_COSIM_MAX_UNZIPPED_MB\)",
        ),
        (
            "SRM_COSIM_MAX_ZIP_ENTRIES",
            "{entries - 1}",  # one fewer than the plant under test holds (41 shipped, fewer when linux64 only)
            [],
            r"holds \d+ entries, more than the {entries - 1} an archive may \(SRM_COSIM_MAX_ZIP_ENTRIES\)",
        ),
        (
            "SRM_COSIM_MAX_ZIP_RATIO",
            "abc",
            [],
            None,
        ),
    ],
)
def test_the_bomb_limits_are_set_by_the_environment(place, plant_fmu, variable, value, extra, message):
    fmu = copy_with(plant_fmu, place / "in" / "big.fmu", extra)
    with zipfile.ZipFile(fmu) as archive:
        below = str(len(archive.infolist()) - 1)
    value = value.replace("{entries - 1}", below)
    message = None if message is None else message.replace("{entries - 1}", below)
    proc = cli(place, "info", str(fmu), **{variable: value})
    if message is None:
        refused(proc, rf"srm-cosim: {variable}=abc: expected a positive number")
    else:
        refused(proc, rf"srm-cosim: FMU '{re.escape(str(fmu))}': {message}")
    nothing_written_outside(place)


# ---------------------------------------------------------------------------------- FMUs: the XML
XML_CASES = {
    "external entity": (with_doctype(EXTERNAL_ENTITY), DTD),
    "billion laughs": (with_doctype(BILLION_LAUGHS), DTD),
    "100 levels deep": (nested(100), DEEP),
    "5000 levels deep": (nested(5000), DEEP),
}


@pytest.mark.parametrize("case", list(XML_CASES))
def test_a_hostile_model_description_is_refused(place, plant_fmu, case):
    change, message = XML_CASES[case]
    fmu = copy_with(
        plant_fmu,
        place / "in" / "xml.fmu",
        [],
        lambda name, data: change(data) if name == "modelDescription.xml" else data,
    )
    refused(cli(place, "info", str(fmu)), rf"srm-cosim: FMU '{re.escape(str(fmu))}': modelDescription\.xml: {message}")
    nothing_written_outside(place)


# ---------------------------------------------------------------------------------- SSPs
@pytest.fixture(scope="module")
def drive_ssp(tmp_path_factory, plant_fmu, controller_fmu) -> Path:
    path, _ = export_drive_ssp(tmp_path_factory.mktemp("ssp") / "drive.ssp", default_map(plant_fmu, controller_fmu))
    return path


def only(member: str, change: Callable[[bytes], bytes]) -> Callable[[str, bytes], bytes]:
    return lambda name, data: change(data) if name == member else data


SSD = "SystemStructure.ssd"
SSV = "resources/parameters/dptc_400rpm.ssv"


def ssp_cases(place: Path) -> dict[str, tuple[list[Entry], Callable[[str, bytes], bytes] | None, str]]:
    def binding(data: bytes) -> bytes:
        return data.replace(
            b"<ssd:ParameterBindings>", b'<ssd:ParameterBindings><ssd:ParameterBinding source="../x.ssv"/>', 1
        )

    def machine_file(data: bytes) -> bytes:
        parameter = b'<ssv:Parameter name="machine_data"><ssv:String value="/etc/passwd"/></ssv:Parameter>'
        return data.replace(b"<ssv:Parameters>", b"<ssv:Parameters>" + parameter, 1)

    def slipping_fmu(data: bytes) -> bytes:
        with zipfile.ZipFile(io.BytesIO(data)) as old:
            buffer = io.BytesIO()
            with zipfile.ZipFile(buffer, "w") as new:
                for info in old.infolist():
                    new.writestr(info, old.read(info.filename))
                new.writestr("../../../evil.txt", b"x")
        return buffer.getvalue()

    return {
        "a member FMU with a zip slip": (
            [],
            only("resources/SRMPlant.fmu", slipping_fmu),
            r"FMU '{ssp}:resources/SRMPlant\.fmu': entry '\.\./\.\./\.\./evil\.txt' leaves the archive's folder .*",
        ),
        "zip slip": ([("../../../evil.txt", b"x")], None, r"SSP '{ssp}': entry '\.\./\.\./\.\./evil\.txt' leaves .*"),
        "symbolic link": (
            [(symlink("resources/evil.txt", "/etc/passwd"), b"/etc/passwd")],
            None,
            r"SSP '{ssp}': entry 'resources/evil\.txt' is a symbolic link; expected regular files and folders only",
        ),
        "duplicate FMU": (
            [("resources/SRMPlant.fmu", b"not the FMU the SSD was written for")],
            None,
            r"SSP '{ssp}': entry 'resources/SRMPlant\.fmu' appears twice; expected each entry once",
        ),
        "a compression bomb": (
            [("resources/zeros.bin", bytes(8 << 20))],
            None,
            r"SSP '{ssp}': entry 'resources/zeros\.bin' is compressed \d+:1, more than the 100:1 .*",
        ),
        "SSD with an external entity": ([], only(SSD, with_doctype(EXTERNAL_ENTITY)), rf"{{ssp}}: {SSD}: {DTD}"),
        "SSD with billion laughs": ([], only(SSD, with_doctype(BILLION_LAUGHS)), rf"{{ssp}}: {SSD}: {DTD}"),
        "SSD 100 levels deep": ([], only(SSD, nested(100)), rf"{{ssp}}: {SSD}: {DEEP}"),
        "SSV with an external entity": ([], only(SSV, with_doctype(EXTERNAL_ENTITY)), rf"{{ssp}}: {SSV}: {DTD}"),
        "a binding outside the archive": (
            [],
            only(SSD, binding),
            rf"{{ssp}}: {SSD}: ParameterBinding names '\.\./x\.ssv', which is not an entry of the archive; "
            "expected a reference inside the SSP",
        ),
        "machine_data set by the SSP": (
            [],
            only(SSD, machine_file),
            r"{ssp}: parameter set 'dptc_400rpm': plant\.machine_data = '/etc/passwd': an SSP may not name a file "
            r"outside the archive; expected \"\" \(the FMU's own data\), "
            r"or give it with --set plant\.machine_data=PATH",
        ),
    }


@pytest.mark.parametrize("case", list(ssp_cases(Path("/x"))))
def test_a_hostile_ssp_is_refused_by_run(place, drive_ssp, case):
    extra, change, message = ssp_cases(place)[case]
    ssp = copy_with(drive_ssp, place / "in" / "hostile.ssp", extra, change)
    proc = cli(place, "run", "--ssp", str(ssp), "--no-plot", "--quiet", "--output", str(place / "out"))
    refused(proc, "srm-cosim: " + message.replace("{ssp}", re.escape(str(ssp))))
    # the SSP's FMUs are extracted when the refusal comes from the values or a member FMU
    nothing_written_outside(place, extracted=case in ("machine_data set by the SSP", "a member FMU with a zip slip"))


def test_our_own_fmus_and_ssp_pass_every_check(plant_fmu, controller_fmu, drive_ssp):
    for path, kind in ((plant_fmu, "FMU"), (controller_fmu, "FMU"), (drive_ssp, "SSP")):
        check_archive(path, kind)
        with zipfile.ZipFile(path) as archive:
            for name in archive.namelist():
                if name.endswith((".xml", ".ssd", ".ssv")):
                    assert safe_root(archive.read(name), f"{path}: {name}") is not None


def test_the_limits_are_far_above_our_fmus(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as archive:
        entries = archive.infolist()
    total = sum(e.file_size for e in entries)
    assert total * 100 < archive_checks.MAX_UNZIPPED_MB * (1 << 20)
    assert max(e.file_size for e in entries) * 100 < archive_checks.MAX_ENTRY_MB * (1 << 20)
    assert max(e.file_size / max(e.compress_size, 1) for e in entries) * 5 < archive_checks.MAX_ZIP_RATIO


# ---------------------------------------------------------------------------------- maps
def test_a_map_may_name_fmus_and_machine_data_anywhere(place, plant_fmu, controller_fmu):
    """The decision (cosim/connections.py): a map is the user's own file, so it names FMUs by a
    path relative to its folder ('..' included) or an absolute one, and machine_data any file."""
    fmus = place / "in" / "fmus"
    fmus.mkdir()
    shutil.copy(plant_fmu, fmus / "SRMPlant.fmu")
    data = place / "in" / "my_machine.txt"
    shutil.copy(Path(unpacked(plant_fmu)) / "resources" / "machine_data.txt", data)
    folder = place / "in" / "maps" / "deep"
    folder.mkdir(parents=True)
    text = default_map_toml(Path("../../fmus/SRMPlant.fmu"), controller_fmu.resolve(), (plant_fmu, controller_fmu))
    text = text.replace("[fmus.controller]", f'parameters = {{ machine_data = "{data}" }}\n[fmus.controller]', 1)
    cmap = folder / "map.toml"
    cmap.write_text(text)
    loaded = load_map(cmap)
    assert loaded.fmus["plant"].path == folder / "../../fmus/SRMPlant.fmu"
    assert loaded.fmus["controller"].path == controller_fmu.resolve()
    assert loaded.fmus["plant"].parameters == {"machine_data": str(data)}
    args = ("run", "--connections", str(cmap), "--no-plot", "--quiet", "--stop-time", "0.002")
    proc = cli(place, *args, "--output", str(place / "out"))
    assert proc.returncode == 0, proc.stderr
    nothing_written_outside(place, extracted=True)


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("path.toml", b"[fmus.plant]\npath = 5\n", r"fmus\.plant\.path: expected the path of an \.fmu file, .*got 5"),
        ("fmus.toml", b"fmus = 3\n", r"fmus: expected a table, got 3"),
        ("params.json", b'{"fmus": {"plant": {"path": "x.fmu", "parameters": [1]}}}', r"fmus\.plant\.parameters: .*"),
        (
            "deep.json",
            b"[" * 100000 + b"]" * 100000,
            r"{map}: nested too deeply to read; expected a JSON connection map",
        ),
        ("junk.toml", b"\x89PNG\r\n\x1a\n\x00\x00", r"{map}: byte 0 is not UTF-8 text; expected a TOML connection map"),
    ],
)
def test_a_malformed_map_is_one_line(place, name, content, message):
    cmap = place / "in" / name
    cmap.write_bytes(content)
    proc = cli(place, "run", "--connections", str(cmap), "--no-plot", "--quiet", "--output", str(place / "out"))
    refused(proc, "srm-cosim: " + message.replace("{map}", re.escape(str(cmap))))
    with pytest.raises(MapError):
        load_map(cmap)
    nothing_written_outside(place)


# ---------------------------------------------------------------------------------- machine data
HEADER = b"srm-machine-data 1\nname m\nphases 3\nrotor_poles 8\n"


@pytest.mark.parametrize(
    "content, line, expected",
    [
        (HEADER + b"axis x deg 784481982\n0 1\n", 5, "the axis length 784481982 announces more values than"),
        (HEADER + b"table psi_xi Wb 100000 100000\n", 5, "the table size 100000 x 100000 announces more values"),
        (HEADER + b"axis x deg -3\n", 5, "a positive number expected for the axis length, found -3"),
        (HEADER + b"axis x deg 2\n0 \x00\x01\xff\xfe\n", 6, "ASCII text expected"),
        (HEADER + b"\x00\x01\x02\x03junk\n", 5, "ASCII text expected, found the control byte 0x00"),
        (HEADER + b"# " + b"9" * 2000 + b"\nend\n", 5, "a line of at most 1000 characters expected, found 2002"),
    ],
)
def test_a_hostile_machine_data_file_is_one_line_naming_the_file(place, monkeypatch, content, line, expected):
    monkeypatch.setattr(machine_data, "MAX_LINE_CHARS", 1000)
    path = place / "in" / "machine.txt"
    path.write_bytes(content)
    with pytest.raises(MachineDataError) as failure:
        machine_data.load(path)
    message = str(failure.value)
    assert message.startswith(f"{path}:{line}: {expected}"), message
    assert "\n" not in message
    nothing_written_outside(place)


def test_a_machine_data_file_too_large_is_refused_before_it_is_read(place, monkeypatch):
    monkeypatch.setattr(machine_data, "MAX_FILE_BYTES", 1 << 20)
    path = place / "in" / "huge.txt"
    path.write_bytes(HEADER + b"0 " * (1 << 20))
    with pytest.raises(
        MachineDataError, match=r"huge\.txt:1: a machine-data file of at most 1 MB expected, found 2 MB"
    ):
        machine_data.load(path)


def test_our_machine_data_still_reads(plant_fmu, controller_fmu):
    for fmu in (plant_fmu, controller_fmu):
        md = machine_data.load(Path(unpacked(fmu)) / "resources" / "machine_data.txt")
        assert md.x.size > 1 and md.psi_xi.shape == (md.x.size, md.i.size)
