"""The master's parts against known answers: the row layout the system structure builds, the
observer's decimation against an undecimated run, failures across the master's chunk boundaries,
model descriptions read once, and the FMU wrapper's life cycle."""

from __future__ import annotations

import numpy as np
import pytest

import srm_cosim.fmi.fmu as fmu_module
from srm_cosim.cosim.connections import map_from_dict
from srm_cosim.cosim.master import CHUNK, InputSignal, Master, SimulationError
from srm_cosim.cosim.system import build_structure, recorded_outputs
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario, default_map
from srm_cosim.fmi.fmu import Fmu, FmuCallError


def probes(probe_fmu, **plant_parameters) -> dict:
    return {
        "fmus": {
            "controller": {"path": str(probe_fmu)},
            "plant": {"path": str(probe_fmu), "parameters": plant_parameters},
        },
        "connections": {"plant.clock": "controller.u", "controller.y": "plant.u"},
        "coupling": {"order": ["controller", "plant"]},
    }


def master(data: dict, **options) -> Master:
    return Master(map_from_dict(data), progress=False, **options)


def test_the_default_drive_layout_feeds_each_input_block_from_its_source_columns(plant_fmu, controller_fmu):
    """Every connected input reads the column its source output is written to; each block of
    inputs from one source is contiguous, so one fmi2SetReal reads it in place."""
    m = Master(default_map(plant_fmu, controller_fmu), inputs=Scenario().inputs(), progress=False)
    s = m.structure
    assert [x.name for x in s.members] == list(m.order)
    column_of = {}  # (fmu, output vr) -> its columns
    for member in s.members:
        for j, vr in enumerate(member.output_vrs):
            column_of.setdefault((member.name, vr), []).append(member.column + j)
    refs = {name: {v.name: v.valueReference for v in md.modelVariables} for name, md in m.descriptions.items()}
    feeds_checked = 0
    for c in m.cmap.connections:
        consumer = s.members[s.index(c.target_fmu)]
        feed = next(f for f in consumer.feeds if s.members[f.source].name == c.source_fmu)
        j = feed.input_vrs.index(refs[c.target_fmu][c.target])
        assert feed.column + j in column_of[(c.source_fmu, refs[c.source_fmu][c.source])]
        feeds_checked += 1
    assert feeds_checked == len(m.cmap.connections)
    # the rows are just wide enough: every output written once per consumer or recording
    assert s.width == sum(len(member.output_vrs) for member in s.members)
    recorded = recorded_outputs(m.descriptions, None)
    assert build_structure(m.cmap, m.descriptions, m.order, recorded) == s  # plain data, rebuilt equal


@pytest.mark.parametrize("coupling", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("decimation", [3, 7])
def test_decimated_recording_equals_every_nth_point_of_a_full_run(probe_fmu, coupling, decimation):
    steps = 2 * CHUNK + 345  # crosses the master's chunk boundaries
    u = np.sin(np.arange(steps) * 0.01)  # a scenario input that changes at every step
    data = probes(probe_fmu)
    del data["connections"]["plant.clock"]
    full = master(data, coupling=coupling, step_size=1e-3, inputs=[InputSignal("controller", "u", u)]).run(steps * 1e-3)
    thin = master(
        data, coupling=coupling, step_size=1e-3, inputs=[InputSignal("controller", "u", u)], decimation=decimation
    ).run(steps * 1e-3)
    # every n-th point, and the stop time itself (4345 steps: 3 and 7 do not divide it)
    kept = np.append(np.arange(0, steps + 1, decimation), steps) if steps % decimation else None
    assert kept is not None and kept[-1] == steps
    np.testing.assert_array_equal(thin.time, full.time[kept])
    assert thin.time[-1] == full.time[-1] == steps * 1e-3
    for fmu, signals in full.signals.items():
        for name, values in signals.items():
            np.testing.assert_array_equal(thin.signals[fmu][name], values[kept], err_msg=f"{fmu}.{name}")
    # the controller reports at t_k+1 the u it held over [t_k, t_k+1]
    np.testing.assert_array_equal(full["controller.y"][1:], u)


@pytest.mark.parametrize("decimation", [1, 4])
def test_a_failure_past_a_chunk_boundary_keeps_every_point_before_it(probe_fmu, decimation):
    """The plant fails at the step starting at 0.3 s (step 3000, in the master's second chunk):
    points 0..3000 were computed, and exactly the kept ones among them come back."""
    h = 1e-4
    run = master(probes(probe_fmu, fail_at=0.29995), step_size=h, decimation=decimation)
    with pytest.raises(SimulationError) as err:
        run.run(0.5)
    assert "plant: fmi2DoStep returned fmi2Error at t = 0.3 s" in str(err.value)
    kept = err.value.result
    assert len(kept.time) == 3000 // decimation + 1
    np.testing.assert_array_equal(kept.time, np.arange(len(kept.time)) * decimation * h)
    k = np.arange(len(kept.time)) * decimation  # the clock is t + h after each step
    np.testing.assert_allclose(kept["plant.clock"], np.where(k >= 1, k * h, 0.0), rtol=0, atol=1e-15)


def test_a_run_reads_each_model_description_once(monkeypatch, plant_fmu, controller_fmu):
    reads: list[str] = []
    original = fmu_module.read_model_description

    def counting(path, *args, **kwargs):
        reads.append(str(path))
        return original(path, *args, **kwargs)

    monkeypatch.setattr(fmu_module, "read_model_description", counting)
    monkeypatch.setattr(fmu_module, "_DESCRIBED", {})
    run_drive(Scenario(stop_time=0.01), plant=plant_fmu, controller=controller_fmu, progress=False)
    assert sorted(reads) == sorted([str(plant_fmu), str(controller_fmu)])
    run_drive(Scenario(stop_time=0.01), plant=plant_fmu, controller=controller_fmu, progress=False)
    assert len(reads) == 2  # and not again for a second run in the same process


def test_the_fmu_wrapper_frees_its_instance_on_every_path(probe_fmu):
    with Fmu(probe_fmu, "a") as a:
        a.initialize({"fail_at": 0.0015})
        a.do_step(1e-3)
        a.do_step(1e-3)
        assert a.time == pytest.approx(2e-3, abs=0) and a.get_reals(["clock"]) == [2e-3]
        with pytest.raises(FmuCallError) as err:
            a.do_step(1e-3)
        assert err.value.function == "fmi2DoStep" and err.value.time == 2e-3
        assert any("failing on purpose" in m for m in err.value.messages)
    assert a.freed
    a.close()  # a second close does nothing
    with pytest.raises(KeyError, match="a: no variable named 'nope'"):
        with Fmu(probe_fmu, "a") as b:
            b.set({"nope": 1.0})
    assert b.freed


def test_what_the_caller_sets_by_name_wins_over_the_map(probe_fmu):
    """A map gives the controller's input u = 1; an override (`--set controller.u=2.5`) replaces
    it, as the Master documents: overrides apply over the map's values."""
    data = probes(probe_fmu)
    del data["connections"]["plant.clock"]
    data["fmus"]["controller"]["inputs"] = {"u": 1.0}
    plain = master(data, step_size=1e-3).run(5e-3)
    assert plain["controller.y"][1:].tolist() == [1.0] * 5
    overridden = master(data, step_size=1e-3, overrides={"controller": {"u": 2.5}}).run(5e-3)
    assert overridden["controller.y"][1:].tolist() == [2.5] * 5
