"""FMU states across processes: a state serialized in one process (tests/c/state_xproc.c save)
and restored in a fresh one (load) continues bit for bit, for every FMU; a state made with other
machine data, or by another FMU, is refused with a message that says so."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from c_drivers import ALL_FMUS, compile_driver, fmu_file, library_args
from srm_cosim.fmi.fmu import unpacked
from test_threads import PLANS

pytestmark = pytest.mark.robustness

BEFORE, AFTER = 150, 150


@pytest.fixture(scope="module")
def driver(tmp_path_factory) -> Path:
    return compile_driver("state_xproc", tmp_path_factory.mktemp("xproc") / "state_xproc")


def items(model: str, refs: dict[str, int], extra: dict[str, str] | None = None) -> list[str]:
    settings, inputs, outputs = PLANS[model]
    out = [f"{kind[0]}{refs[name]}={kind[1:]}" for name, kind in {**settings, **(extra or {})}.items()]
    out += [f"u{refs[name]}={span}" for name, span in inputs.items()]
    return out + [f"o{refs[name]}" for name in outputs]


def run(
    driver: Path, mode: str, fmu: Path, state: Path, extra: dict[str, str] | None = None, model: str = "", before=BEFORE
):
    args, refs = library_args(fmu)
    cmd = [str(driver), mode, *args, str(state), str(before), str(AFTER), "1e-4", *items(model, refs, extra)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("model", ALL_FMUS)
def test_a_state_restored_in_a_fresh_process_continues_bit_for_bit(driver, model, tmp_path):
    fmu = fmu_file(model)
    state = tmp_path / "state.bin"
    saved = run(driver, "save", fmu, state, model=model)
    assert saved.returncode == 0, saved.stderr
    loaded = run(driver, "load", fmu, state, model=model)
    assert loaded.returncode == 0, loaded.stderr
    assert len(saved.stdout.splitlines()) == AFTER
    assert loaded.stdout == saved.stdout  # every output of every step, in hex floats: every bit
    # and what the state carried mattered: the same steps from a fresh start give other outputs
    fresh = run(driver, "save", fmu, tmp_path / "fresh.bin", model=model, before=0)
    assert fresh.returncode == 0
    assert [line.split()[1:] for line in fresh.stdout.splitlines()] != [
        line.split()[1:] for line in saved.stdout.splitlines()
    ]


def test_a_state_made_with_other_machine_data_is_refused(driver, plant_fmu, controller_fmu, tmp_path):
    """The plant saved with the controller's (coarse) tables as its machine_data, restored into a
    plant on its own shipped tables: refused, saying why."""
    other = Path(unpacked(controller_fmu)) / "resources" / "machine_data.txt"
    state = tmp_path / "state.bin"
    saved = run(driver, "save", plant_fmu, state, {"machine_data": f"s{other}"}, model="SRMPlant")
    assert saved.returncode == 0, saved.stderr
    loaded = run(driver, "load", plant_fmu, state, model="SRMPlant")
    assert loaded.returncode == 4, loaded.stdout + loaded.stderr
    assert "fmi2SetFMUstate" in loaded.stderr and "other machine data" in loaded.stderr, loaded.stderr
    # with the same machine data given, the same state is taken
    again = run(driver, "load", plant_fmu, state, {"machine_data": f"s{other}"}, model="SRMPlant")
    assert again.returncode == 0 and again.stdout == saved.stdout, again.stderr


def test_a_state_of_another_fmu_is_refused(driver, plant_fmu, probe_fmu, tmp_path):
    state = tmp_path / "probe.bin"
    assert run(driver, "save", probe_fmu, state, model="Probe").returncode == 0
    loaded = run(driver, "load", plant_fmu, state, model="SRMPlant")
    assert loaded.returncode == 4
    assert "fmi2DeSerializeFMUstate" in loaded.stderr and "another FMU (GUID differs)" in loaded.stderr, loaded.stderr
