"""Two instances of each FMU stepped in two threads of one process give what two runs one after
the other give, bit for bit, with the FMUs and the driver (tests/c/fmu_threads.c) built with
ThreadSanitizer: any data race between the instances is a report, and a report fails the test."""

from __future__ import annotations

import os
import subprocess

import pytest

from c_drivers import ALL_FMUS, TSAN_DIR, TSAN_FLAGS, compile_driver, library_args, tsan_fmu

# per FMU: settings in initialization mode, inputs drawn anew before every step (lo:hi), outputs
PLANS = {
    "SRMPlant": (
        {"speed_mode": "i1", "omega_set": "r41.9", "pwm_mode": "i1"},
        {"duty[1]": "-1:1", "duty[2]": "-1:1", "duty[3]": "-1:1"},
        ["i[1]", "i[2]", "i[3]", "T_e", "E_in", "theta"],
    ),
    "DPTCController": (
        {"control_mode": "i1"},
        {"i[1]": "0:8", "i[2]": "0:8", "i[3]": "0:8", "theta": "0:0.5", "omega": "40:44", "T_ref_in": "2:8"},
        ["duty[1]", "duty[2]", "duty[3]", "T_ref_phase[1]", "T_est"],
    ),
    "Probe": ({}, {"u": "-5:5"}, ["y", "clock"]),
    "HysteresisController": (
        {},
        {"phase_current[1]": "0:10", "phase_current[2]": "0:10", "phase_current[3]": "0:10", "rotor_angle": "0:1"},
        ["gate[1]", "gate[2]", "gate[3]"],
    ),
    "AngleProbe": ({}, {"rotor_angle": "0:6", "temperature": "-20:80"}, ["angle_received", "temperature_kelvin"]),
}
STEPS = 400


@pytest.fixture(scope="module")
def driver():
    return compile_driver("fmu_threads", TSAN_DIR / "fmu_threads", TSAN_FLAGS, ["-lpthread"])


@pytest.mark.parametrize("model", ALL_FMUS)
def test_two_instances_in_two_threads_equal_the_sequential_runs(driver, model):
    args, refs = library_args(tsan_fmu(model))
    settings, inputs, outputs = PLANS[model]
    items = [f"{kind[0]}{refs[name]}={kind[1:]}" for name, kind in settings.items()]
    items += [f"u{refs[name]}={span}" for name, span in inputs.items()]
    items += [f"o{refs[name]}" for name in outputs]
    env = {**os.environ, "TSAN_OPTIONS": "halt_on_error=1 exitcode=66"}
    env.pop("LD_PRELOAD", None)  # the sanitizer tier preloads ASan, which cannot share a process with TSan
    result = subprocess.run(
        [str(driver), *args, str(STEPS), "1e-4", *items], capture_output=True, text=True, timeout=300, env=env
    )
    print(result.stdout)
    assert "ThreadSanitizer" not in result.stderr, result.stderr
    assert result.returncode == 0, result.stdout + result.stderr
    assert "identical to the sequential runs; the two runs differ" in result.stdout
