"""SRMPlant under bad input: every fault is a clear error that names the thing, never a crash."""

from __future__ import annotations

import ctypes
import math
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

from importers import copy_unpacked
from srm_cosim.fmi.fmu import FMI2_ERROR, Fmu, FmuCallError
from srm_cosim.machine.speed import rpm_to_rad_per_s

pytestmark = pytest.mark.robustness

HELD_400 = {"speed_mode": 1, "omega_set": rpm_to_rad_per_s(400)}


def run_pattern(plant: Fmu, duties: np.ndarray, h: float = 1e-4) -> np.ndarray:
    out = []
    for d in duties:
        plant.set({"duty[1]": d[0], "duty[2]": d[1], "duty[3]": d[2]})
        plant.do_step(h)
        out.append(plant.get_reals(["i[1]", "i[2]", "i[3]", "T_e", "T_e_mean", "E_in"]))
    return np.array(out)


def state_blob_layout(blob: bytes, guid: str) -> tuple[int, int]:
    """Where the GUID and the payload start in a serialized state (fmu_src/common/fmi2_cs.c: a
    header of 32-bit words, among them the GUID length and the payload size, then the GUID,
    then the payload up to the end), found from the blob and its header, not from fixed offsets."""
    at = blob.index(guid.encode())
    payload = at + len(guid)
    assert at % 4 == 0, at
    header = struct.unpack(f"<{at // 4}I", blob[:at])
    assert len(guid) in header and len(blob) - payload in header, (header, len(guid), len(blob) - payload)
    return at, payload


def pattern(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(n, 3))


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["duty[2]", "T_load", "omega_set"])
def test_non_finite_input_is_an_error_naming_the_variable(plant_fmu, open_fmu, name, value):
    plant = open_fmu(plant_fmu)
    with pytest.raises(FmuCallError) as err:
        plant.set_reals([name], [value])  # straight to fmi2SetReal: Fmu.set refuses it before the FMU sees it
    assert err.value.function == "fmi2SetReal"
    assert any(f"'{name}'" in m and "finite" in m for m in err.value.messages)


def test_duty_outside_range_saturates_with_a_warning(plant_fmu, open_fmu):
    plant = open_fmu(plant_fmu)
    plant.set({"duty[1]": 1.5, "duty[3]": -7.0})
    assert plant.get("duty[1]") == 1.0 and plant.get("duty[3]") == -1.0
    assert sum("logStatusWarning" in m and "'duty[1]'" in m for m in plant.messages) == 1


@pytest.mark.parametrize(
    "name, value, expected",
    [
        ("R", -0.1, ">= 0"),
        ("J", 0.0, "> 0"),
        ("J", -1.0, "> 0"),
        ("U_dc", 0.0, "> 0"),
        ("U_dc", -300.0, "> 0"),
        ("B", -1e-3, ">= 0"),
        ("max_substep", 0.0, "within 1e-9..1 s"),
        ("max_substep", 1e-12, "within 1e-9..1 s"),
        ("T_pwm", 1e-25, "within 1e-6..1 s"),
        ("T_pwm", 0.0, "within 1e-6..1 s"),
        ("pwm_mode", 2, "0 (average) or 1 (carrier)"),
        ("speed_mode", -1, "0 (free) or 1 (held)"),
    ],
)
def test_non_physical_parameters_are_rejected_at_initialization(plant_fmu, open_fmu, name, value, expected):
    with pytest.raises(FmuCallError) as err:
        open_fmu(plant_fmu, {name: value})
    assert any(f"'{name}'" in m and expected in m for m in err.value.messages), err.value.messages


def corrupted_copy(plant_fmu: Path, tmp_path: Path, text: str | None) -> str:
    target = copy_unpacked(plant_fmu, tmp_path / "fmu")
    data = target / "resources" / "machine_data.txt"
    if text is None:
        data.unlink()
    else:
        data.write_text(text)
    return str(target)


def test_missing_machine_data_fails_instantiation(plant_fmu, open_fmu, tmp_path):
    unzipdir = corrupted_copy(plant_fmu, tmp_path, None)
    with pytest.raises(FmuCallError) as err:
        open_fmu(plant_fmu, unzipdir=unzipdir)
    assert err.value.function == "fmi2Instantiate"
    assert any("machine_data.txt:0: cannot open" in m for m in err.value.messages), err.value.messages


def test_malformed_machine_data_fails_instantiation_with_file_and_line(plant_fmu, plant_dir, open_fmu, tmp_path):
    from md_corruptions import corruptions

    good = (Path(plant_dir) / "resources" / "machine_data.txt").read_text()
    cases = corruptions(good)
    assert len(cases) >= 7
    for k, (label, text, line) in enumerate(cases):
        unzipdir = corrupted_copy(plant_fmu, tmp_path / str(k), text)
        with pytest.raises(FmuCallError) as err:
            open_fmu(plant_fmu, unzipdir=unzipdir)
        assert err.value.function == "fmi2Instantiate", label
        assert any(f"machine_data.txt:{line}:" in m for m in err.value.messages), (label, err.value.messages)


def test_machine_data_parameter_with_a_bad_file_fails_initialization(plant_fmu, plant_dir, open_fmu, tmp_path):
    from md_corruptions import corruptions

    good = (Path(plant_dir) / "resources" / "machine_data.txt").read_text()
    label, text, line = corruptions(good)[0]
    bad = tmp_path / "user machine.txt"
    bad.write_text(text)
    with pytest.raises(FmuCallError) as err:
        open_fmu(plant_fmu, {"machine_data": str(bad)})
    assert any(f"{bad}:{line}:" in m for m in err.value.messages), err.value.messages
    with pytest.raises(FmuCallError) as err:
        open_fmu(plant_fmu, {"machine_data": "relative/path.txt"})
    assert any("absolute path" in m for m in err.value.messages)


def test_machine_data_parameter_accepts_a_file_uri(plant_fmu, plant_dir, open_fmu, tmp_path):
    copy = tmp_path / "my data%.txt"
    shutil.copy(Path(plant_dir) / "resources" / "machine_data.txt", copy)
    uri = copy.as_uri()
    assert "%25" in uri
    reference = run_pattern(open_fmu(plant_fmu, HELD_400), pattern(30, 1))
    via_uri = run_pattern(open_fmu(plant_fmu, {**HELD_400, "machine_data": uri}), pattern(30, 1))
    assert np.array_equal(reference, via_uri)


def test_wrong_guid_is_rejected_with_a_message(plant_fmu, open_fmu):
    with pytest.raises(FmuCallError) as err:
        open_fmu(plant_fmu, guid="{00000000-0000-0000-0000-000000000000}")
    assert err.value.function == "fmi2Instantiate"
    assert any("wrong GUID" in m for m in err.value.messages)


def test_illegal_call_sequence_is_rejected_with_a_message(plant_fmu, open_fmu):
    plant = open_fmu(plant_fmu, initialize=False)
    with pytest.raises(FmuCallError) as err:
        plant.do_step(1e-4)
    assert any("fmi2DoStep: illegal call sequence" in m for m in err.value.messages)

    plant = open_fmu(plant_fmu)
    with pytest.raises(FmuCallError) as err:
        plant.set({"R": 1.0})
    assert any("'R' cannot be set now" in m for m in err.value.messages)

    plant = open_fmu(plant_fmu)
    with pytest.raises(FmuCallError) as err:
        plant.exit_initialization_mode()
    assert any("fmi2ExitInitializationMode: illegal call sequence" in m for m in err.value.messages)

    plant = open_fmu(plant_fmu)
    with pytest.raises(FmuCallError) as err:
        plant.do_step(1e-4, t=0.5)
    assert any("does not match the FMU time" in m for m in err.value.messages)
    # after an error only reset and free are legal; terminate is tolerated
    with pytest.raises(FmuCallError):
        plant.do_step(1e-4)
    plant.fmpy.terminate()
    plant.reset()
    plant.initialize(HELD_400)
    plant.do_step(1e-4)


def test_two_instances_in_one_process_are_independent(plant_fmu, open_fmu):
    alone = run_pattern(open_fmu(plant_fmu, HELD_400, instance_name="alone"), pattern(40, 2))
    a = open_fmu(plant_fmu, HELD_400, instance_name="a")
    b = open_fmu(plant_fmu, {"speed_mode": 0, "omega_0": 10.0}, instance_name="b")
    pa, pb = pattern(40, 2), pattern(40, 3)
    interleaved = []
    for k in range(40):
        interleaved.append(run_pattern(a, pa[k : k + 1])[0])
        run_pattern(b, pb[k : k + 1])
    assert np.array_equal(alone, np.array(interleaved))


def test_restoring_a_state_reproduces_outputs_bit_for_bit(plant_fmu, open_fmu):
    plant = open_fmu(plant_fmu, HELD_400)
    run_pattern(plant, pattern(50, 4))
    state = plant.get_state()
    grid_saved = plant.grid
    first = run_pattern(plant, pattern(50, 5))
    plant.set_state(state)
    plant.grid = grid_saved
    second = run_pattern(plant, pattern(50, 5))
    assert np.array_equal(first, second)

    blob = plant.serialize_state(state)
    plant.free_state(state)
    other = open_fmu(plant_fmu, HELD_400, instance_name="other")
    restored = other.deserialize_state(blob)
    other.set_state(restored)
    other.free_state(restored)
    other.grid = grid_saved
    third = run_pattern(other, pattern(50, 5))
    assert np.array_equal(first, third)


def test_foreign_or_truncated_state_blobs_are_rejected(plant_fmu, open_fmu):
    plant = open_fmu(plant_fmu, HELD_400)
    run_pattern(plant, pattern(5, 6))
    state = plant.get_state()
    blob = plant.serialize_state(state)
    plant.free_state(state)
    guid = plant.model_description.guid
    at, _ = state_blob_layout(blob, guid)
    # another FMU's GUID of the same length: every hex digit of ours moved on by one
    other_guid = guid.encode().translate(bytes.maketrans(b"0123456789abcdef", b"123456789abcdef0"))
    assert other_guid != guid.encode() and len(other_guid) == len(guid)
    foreign = blob[:at] + other_guid + blob[at + len(guid) :]
    cases = {
        "truncated": blob[:-8],
        "header only": blob[:at],
        "part of the header": blob[: at // 2],
        "bad magic": b"XXXX" + blob[4:],  # the magic number opens the blob
        "foreign GUID": foreign,
        "too long": blob + b"\0",
    }
    for label, bad in cases.items():
        plant.messages.clear()
        with pytest.raises(FmuCallError) as err:
            plant.deserialize_state(bad)
        assert err.value.function == "fmi2DeSerializeFMUstate", label
        assert any("fmi2DeSerializeFMUstate" in m for m in plant.messages), label


def test_a_duplicate_header_record_is_rejected_with_its_line(plant_fmu, plant_dir, open_fmu, tmp_path):
    good = (Path(plant_dir) / "resources" / "machine_data.txt").read_text().splitlines(keepends=True)
    after_axis = next(k for k, line in enumerate(good) if line.startswith("axis x")) + 2
    bad = "".join(good[:after_axis] + ["rotor_poles 6\n"] + good[after_axis:])
    unzipdir = corrupted_copy(plant_fmu, tmp_path, bad)
    with pytest.raises(FmuCallError) as err:
        open_fmu(plant_fmu, unzipdir=unzipdir)
    assert any(f"machine_data.txt:{after_axis + 1}: 'rotor_poles' appears twice" in m for m in err.value.messages)


def test_state_blobs_with_a_corrupt_payload_are_rejected(plant_fmu, open_fmu):
    """A blob whose header is right but whose content is not (a call-sequence state that does not
    exist, a parameter the FMU would refuse) is refused by fmi2SetFMUstate; the instance keeps going."""
    odd_period = 1.2345678e-4
    plant = open_fmu(plant_fmu, {**HELD_400, "T_pwm": odd_period})
    run_pattern(plant, pattern(5, 8))
    state = plant.get_state()
    blob = plant.serialize_state(state)
    plant.free_state(state)
    _, payload = state_blob_layout(blob, plant.model_description.guid)
    # the payload opens with the call-sequence state, one bit of an enum: make it 0, no state at all
    phase = struct.unpack_from("<i", blob, payload)[0]
    assert phase > 0 and phase & (phase - 1) == 0, phase
    cases = {
        "call-sequence state 0": blob[:payload] + struct.pack("<i", 0) + blob[payload + 4 :],
        "T_pwm = 0": blob.replace(struct.pack("<d", odd_period), struct.pack("<d", 0.0)),
    }
    assert cases["T_pwm = 0"] != blob
    expected = {"call-sequence state 0": "the state is corrupt", "T_pwm = 0": "'T_pwm' = 0 s must be within"}
    for label, bad in cases.items():
        plant.messages.clear()
        state = plant.deserialize_state(bad)
        with pytest.raises(FmuCallError) as err:
            plant.set_state(state)
        plant.free_state(state)
        assert err.value.function == "fmi2SetFMUstate", label
        assert any(expected[label] in m for m in plant.messages), (label, plant.messages)
        plant.do_step(1e-4)  # the instance was left as it was


def test_a_state_is_not_restored_into_an_instance_with_other_machine_data(plant_fmu, plant_dir, open_fmu, tmp_path):
    other = tmp_path / "other.txt"
    text = (Path(plant_dir) / "resources" / "machine_data.txt").read_text()
    other.write_text(text.replace("name ", "name other copy of ", 1))
    a = open_fmu(plant_fmu, {**HELD_400, "machine_data": str(other)}, instance_name="a")
    run_pattern(a, pattern(5, 9))
    saved = a.get_state()
    blob = a.serialize_state(saved)
    a.free_state(saved)
    b = open_fmu(plant_fmu, HELD_400, instance_name="b")
    state = b.deserialize_state(blob)
    with pytest.raises(FmuCallError):
        b.set_state(state)
    b.free_state(state)
    assert any("saved with other machine data" in m for m in b.messages)
    # restoring right after instantiation is allowed (FMI 2.0 4.2.4) when the tables match
    c = open_fmu(plant_fmu, instance_name="c", initialize=False)
    own = a.deserialize_state(blob)
    with pytest.raises(FmuCallError):
        c.set_state(own)  # c has the shipped tables, a used other ones
    a.free_state(own)
    fresh = open_fmu(plant_fmu, initialize=False, instance_name="d")
    snapshot = fresh.get_state()  # legal right after instantiation
    fresh.set_state(snapshot)
    fresh.free_state(snapshot)


def test_a_diverging_state_is_an_error_not_a_crash(plant_fmu, open_fmu):
    plant = open_fmu(plant_fmu, {"speed_mode": 1, "omega_set": 0.0})
    plant.set({"omega_set": 1e308})
    with pytest.raises(FmuCallError) as err:
        plant.do_step(3.0)
    assert any("diverged" in m for m in err.value.messages), err.value.messages


def test_debug_logging_with_a_null_category_array_is_an_error(plant_fmu, open_fmu):
    plant = open_fmu(plant_fmu, initialize=False)
    status = plant.fmpy.dll.fmi2SetDebugLogging(ctypes.c_void_p(plant.component), 1, ctypes.c_size_t(2), None)
    assert status == FMI2_ERROR
    assert any("the array is NULL" in m for m in plant.messages)
