"""The build fingerprint in every serialized FMU state (fmu_src/common/fmi2_cs.c, build_fmu.py's
fingerprint()): a state serialized by one build of the plant is refused by another build (other C
flags), with a message naming both fingerprints; the same build takes it back. The fingerprint holds
no path: the same tree built in two folders gives the same fingerprint and the same FMU bytes."""

from __future__ import annotations

import re
import sys
import zipfile
from pathlib import Path

import pytest

from srm_cosim.fmi.fmu import Fmu
from srm_cosim.fmi.instance import FmuCallError

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "build_scripts"))
import build_fmu  # noqa: E402

HEADER = "sources/build_fingerprint.h"


def build(tmp: Path, name: str, flags: tuple[str, ...]) -> Path:
    return build_fmu.build("SRMPlant", tmp / name / "out", tmp / name / "build", False, flags, ["linux64"])


def fingerprint_of(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as archive:
        text = archive.read(HEADER).decode()
    return re.search(r'#define BUILD_FINGERPRINT "([0-9a-f]{16})"', text).group(1)


def stepped_state(fmu: Path) -> tuple[bytes, list[float]]:
    """A state after 20 steps, and the outputs of the 10 steps after it."""
    with Fmu(fmu, logging_on=True) as plant:
        plant.initialize({"speed_mode": 1, "omega_set": 41.9})
        for _ in range(20):
            plant.set_reals(["duty[1]", "duty[2]"], [0.4, -0.2])
            plant.do_step(1e-4)
        state = plant.get_state()
        blob = plant.serialize_state(state)
        plant.free_state(state)
        after = []
        for _ in range(10):
            plant.do_step(1e-4)
            after += plant.get_reals(["i[1]", "i[2]", "T_e", "E_in"])
    return blob, after


def restore(fmu: Path, blob: bytes) -> tuple[list[float], list[str]]:
    """Deserializes and restores `blob` in a fresh instance of `fmu`, steps 10 times; the outputs.
    Raises FmuCallError (with the FMU's messages) if the state is refused."""
    with Fmu(fmu, logging_on=True) as plant:
        plant.initialize({"speed_mode": 1, "omega_set": 41.9})
        state = plant.deserialize_state(blob)
        plant.set_state(state)
        plant.free_state(state)
        plant.grid = (0.0, 1e-4, 20)  # the wrapper's clock: the restored FMU's, 20 steps from 0
        after = []
        for _ in range(10):
            plant.do_step(1e-4)
            after += plant.get_reals(["i[1]", "i[2]", "T_e", "E_in"])
        return after, list(plant.messages)


@pytest.fixture(scope="module")
def variants(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("fingerprint")
    return {
        "a": build(tmp, "a", ()),
        "a_elsewhere": build(tmp, "elsewhere/deeper", ()),
        "b": build(tmp, "b", ("-DSRM_FINGERPRINT_TEST",)),
    }


def test_another_build_refuses_the_state_naming_both_fingerprints(variants):
    a, b = fingerprint_of(variants["a"]), fingerprint_of(variants["b"])
    assert a != b
    blob, _ = stepped_state(variants["a"])
    assert blob.endswith(a.encode())  # the payload closes with the fingerprint
    with pytest.raises(FmuCallError) as error:
        restore(variants["b"], blob)
    assert error.value.function == "fmi2DeSerializeFMUstate"
    assert any(f"the state is from build {a}, this FMU is build {b}" in m for m in error.value.messages), (
        error.value.messages
    )


def test_the_same_build_takes_the_state_back_bit_for_bit(variants):
    blob, after = stepped_state(variants["a"])
    again, _ = restore(variants["a"], blob)
    assert again == after
    # built from the same tree in another folder: the same build, the same fingerprint and FMU
    assert fingerprint_of(variants["a_elsewhere"]) == fingerprint_of(variants["a"])
    assert variants["a_elsewhere"].read_bytes() == variants["a"].read_bytes()
    elsewhere, _ = restore(variants["a_elsewhere"], blob)
    assert elsewhere == after


def test_the_fingerprint_is_of_the_sources_and_flags_only(variants, tmp_path):
    with zipfile.ZipFile(variants["a"]) as archive:
        names = [n for n in archive.namelist() if n.startswith("sources/") and n != HEADER]
        archive.extractall(tmp_path, names)
    files = [tmp_path / n for n in names if n.endswith((".c", ".h"))]
    assert build_fmu.fingerprint(files, build_fmu.CFLAGS) == fingerprint_of(variants["a"])
    assert build_fmu.fingerprint(files, [*build_fmu.CFLAGS, "-O1"]) != fingerprint_of(variants["a"])
