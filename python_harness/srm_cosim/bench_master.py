"""Master benchmarks for `make bench`: the master's own cost per step with two trivial FMUs,
against a raw-ctypes floor loop making the same FMI calls; the default scenario's wall time per
simulated second; and the full comparison table's wall time."""

from __future__ import annotations

import ctypes
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from .connections import ConnectionMap, map_from_dict
from .fmu import Fmu
from .locations import ROOT, test_fmu_path
from .master import Master

PROBE = test_fmu_path("Probe")
Row = tuple[str, float, str]


def ensure_probe() -> Path:
    if not PROBE.exists():
        subprocess.run(
            [sys.executable, str(ROOT / "build_scripts" / "build_fmu.py"), "Probe"], check=True, capture_output=True
        )
    return PROBE


def probe_map() -> ConnectionMap:
    return map_from_dict(
        {
            "fmus": {"controller": {"path": str(ensure_probe())}, "plant": {"path": str(PROBE)}},
            "connections": {"plant.clock": "controller.u", "controller.y": "plant.u"},
        }
    )


def master_cost(steps: int) -> float:
    master = Master(probe_map(), step_size=1e-4, record={"controller": ["y"], "plant": ["clock"]}, progress=False)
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


def best_of(fn: Callable[[int], float], steps: int, repeats: int = 5) -> float:
    return min(fn(steps) for _ in range(repeats))


def run() -> list[Row]:
    steps = 100_000
    floor = best_of(floor_cost, steps)
    master = best_of(master_cost, steps)
    rows = [
        ("master step, 2 trivial FMUs, Jacobi (best of 5)", master * 1e6, "us"),
        ("raw ctypes floor, same 6 FMI calls (best of 5)", floor * 1e6, "us"),
        ("master / floor", master / floor, "x"),
    ]
    try:
        from .bench_scenarios import run as scenario_rows
    except ModuleNotFoundError:
        return rows
    return rows + scenario_rows()
