"""Master benchmarks for `make bench`: the master's own cost per step with two trivial FMUs,
against a raw-ctypes floor loop making the same FMI calls, and what a unit conversion adds; the
default scenario's wall time per simulated second; and the full comparison table's wall time.

    python -m benchmarks.master     the master's rows only (a few seconds)"""

from __future__ import annotations

import ctypes
import time
from functools import partial
from pathlib import Path

from benchmarks.build import ensure_test_fmu
from benchmarks.timing import BenchRow, best_of
from srm_cosim.cosim.connections import ConnectionMap, map_from_dict
from srm_cosim.cosim.master import Master
from srm_cosim.fmi.fmu import Fmu
from srm_cosim.locations import test_fmu_path

PROBE = test_fmu_path("Probe")
ANGLE_PROBE = test_fmu_path("AngleProbe")


def ensure_probe() -> Path:
    return ensure_test_fmu(PROBE)


def probe_map() -> ConnectionMap:
    return map_from_dict(
        {
            "fmus": {"controller": {"path": str(ensure_probe())}, "plant": {"path": str(PROBE)}},
            "connections": {"plant.clock": "controller.u", "controller.y": "plant.u"},
        }
    )


def angle_probe_map(converted: bool) -> ConnectionMap:
    """Two AngleProbes feeding each other's angle and one's temperature to the other: in degC as
    it is, or (converted) in K, which the master converts to degC. The same FMI calls either way."""
    temperature = "a.temperature_kelvin" if converted else "a.temperature_received"
    return map_from_dict(
        {
            "fmus": {
                "a": {"path": str(ensure_test_fmu(ANGLE_PROBE)), "inputs": {"temperature": 20.0}},
                "b": {"path": str(ANGLE_PROBE)},
            },
            "connections": {
                "a.angle_received": "b.rotor_angle",
                "b.angle_received": "a.rotor_angle",
                temperature: "b.temperature",
            },
        }
    )


def master_cost(steps: int, cmap: ConnectionMap | None = None, kernel: str = "python") -> float:
    """The master's wall time per step (its Python loop, or the native kernel); by default on the
    Probe pair, recording one output each."""
    if cmap is None:
        record = {"controller": ["y"], "plant": ["clock"]}
        master = Master(probe_map(), step_size=1e-4, record=record, progress=False, kernel=kernel)
    else:
        master = Master(cmap, step_size=1e-4, record={name: [] for name in cmap.fmus}, progress=False, kernel=kernel)
    t0 = time.perf_counter()
    master.run(steps * 1e-4)
    return (time.perf_counter() - t0) / steps


def floor_cost(steps: int) -> float:
    """The same FMI calls as one Jacobi step of the master (2 x SetReal, DoStep, GetReal), from a
    plain Python loop over preallocated ctypes buffers: the floor any Python master pays."""
    with Fmu(ensure_probe(), "a") as a, Fmu(PROBE, "b") as b:
        a.initialize()
        b.initialize()
        vr_u, vr_out = (ctypes.c_uint * 1)(*a.refs(["u"])), (ctypes.c_uint * 1)(*a.refs(["clock"]))
        slots = (ctypes.c_double * 2)()  # passed as plain addresses, as the master passes its rows
        va, vb = ctypes.addressof(slots), ctypes.addressof(slots) + ctypes.sizeof(ctypes.c_double)
        ca, cb = a.component, b.component
        get_a, set_a, step_a = a.c_get_real, a.c_set_real, a.c_do_step
        get_b, set_b, step_b = b.c_get_real, b.c_set_real, b.c_do_step
        h = 1e-4
        t0 = time.perf_counter()
        for k in range(steps):
            t = k * h
            set_a(ca, vr_u, 1, vb)
            set_b(cb, vr_u, 1, va)
            step_a(ca, t, h, 1)
            step_b(cb, t, h, 1)
            get_a(ca, vr_out, 1, va)
            get_b(cb, vr_out, 1, vb)
        return (time.perf_counter() - t0) / steps


def master_rows() -> list[BenchRow]:
    steps = 100_000
    floor = best_of(partial(floor_cost, steps))
    master = best_of(partial(master_cost, steps))
    native = best_of(partial(master_cost, steps, kernel="native"))
    plain = best_of(lambda: master_cost(steps, angle_probe_map(converted=False)))
    converted = best_of(lambda: master_cost(steps, angle_probe_map(converted=True)))
    native_converted = best_of(lambda: master_cost(steps, angle_probe_map(converted=True), "native"))
    return [
        ("master step, 2 trivial FMUs, Jacobi, Python loop (best of 5)", master * 1e6, "us"),
        ("raw ctypes floor, same 6 FMI calls (best of 5)", floor * 1e6, "us"),
        ("master (Python loop) / floor", master / floor, "x"),
        ("master step, 2 trivial FMUs, Jacobi, native kernel (best of 5)", native * 1e6, "us"),
        ("master step, 2 AngleProbes, 3 connections as they are, Python loop", plain * 1e6, "us"),
        ("  the same with one connection converted (K -> degC)", converted * 1e6, "us"),
        ("  the same converted, native kernel", native_converted * 1e6, "us"),
    ]


def run() -> list[BenchRow]:
    rows = master_rows()
    try:
        from benchmarks.scenarios import run as scenario_rows
    except ModuleNotFoundError:
        return rows
    return rows + scenario_rows()


if __name__ == "__main__":
    for name, value, unit in master_rows():
        print(f"{name:<50}  {value:8.3f} {unit}")
