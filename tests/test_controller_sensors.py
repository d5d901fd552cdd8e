"""DPTCController's sensor chain (docs/controller.md "The sensor chain"): the current readings
(gain, offset, seeded Gaussian noise, ADC), the encoder angle and its speed estimate, each against
an independent computation here; the noise generator's statistics, reproducibility and FMU state;
the parameter checks; and that the defaults leave the controller as it was, bit for bit.

Run with -s to see the measured figures."""

from __future__ import annotations

import math
import os
import struct
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from srm_cosim.fmi.fmu import Fmu, FmuCallError
from srm_cosim.fmi.members import open_fmu as open_member
from srm_cosim.locations import fmu3_path

TS = 1e-4
CURRENTS = ["i[1]", "i[2]", "i[3]"]
READINGS = ["i_meas[1]", "i_meas[2]", "i_meas[3]"]
SENSED = [*READINGS, "theta_meas", "omega_est"]
# every output of the controller before the sensor chain (the Integers read separately)
OUTPUTS = [
    "duty[1]",
    "duty[2]",
    "duty[3]",
    "T_ref",
    "T_ref_phase[1]",
    "T_ref_phase[2]",
    "T_ref_phase[3]",
    "T_est",
    "omega_lim",
]
INTEGER_OUTPUTS = ["strategy", "alloc_index"]
# a noise level and the number of samples of the statistical tests
SIGMA = 0.1
N_SAMPLES = 20000


def opened(open_fmu, controller_fmu, parameters: dict | None = None) -> Fmu:
    """A controller in torque mode (its inputs alone decide a period), initialized."""
    return open_fmu(controller_fmu, {"control_mode": 1, **(parameters or {})})


def step(fmu: Fmu, currents=(0.0, 0.0, 0.0), theta: float = 0.0, omega: float = 0.0) -> list[float]:
    """One control period with these true inputs; returns i_meas[1..3], theta_meas, omega_est."""
    fmu.set_reals([*CURRENTS, "theta", "omega"], [*currents, theta, omega])
    fmu.do_step(TS)
    return fmu.get_reals(SENSED)


def noise_run(fmu: Fmu, n: int, current: float = 3.0) -> np.ndarray:
    """n periods at a constant true current on every phase: the readings, shape (n, 3)."""
    return np.array([step(fmu, (current, current, current))[:3] for _ in range(n)])


# ---------------------------------------------------------------- the ADC


def nearest_code(x: float, lsb: float, bits: int) -> float:
    """The reading of an ADC of `bits` bits, LSB `lsb`, rounding halves away from zero, computed
    here with exact rational arithmetic for the rounding decision."""
    q = Fraction(x) / Fraction(lsb)
    code = math.floor(q)
    if q - code > Fraction(1, 2) or (q - code == Fraction(1, 2) and q > 0):
        code += 1
    code = max(-(2 ** (bits - 1)), min(2 ** (bits - 1) - 1, code))
    return code * lsb


ADC = {"i_gain": 1.013, "i_offset": -0.07, "adc_bits": 12, "adc_range": 20.0}
LSB = 2 * ADC["adc_range"] / 2 ** ADC["adc_bits"]


def adc_currents() -> list[float]:
    """Currents across and beyond the range, on codes, on half codes and an ulp either side."""
    rng = np.random.default_rng(7)
    g, off = ADC["i_gain"], ADC["i_offset"]
    out = list(rng.uniform(-30.0, 30.0, 1500))
    for code in range(-2050, 2050, 37):
        for target in (code * LSB, (code + 0.5) * LSB):
            i = (target - off) / g
            out += [i, math.nextafter(i, -math.inf), math.nextafter(i, math.inf)]
    return out + [0.0, -0.0, 1e6, -1e6]


@pytest.mark.physics
def test_adc_reading_is_the_nearest_code_of_gain_times_i_plus_offset(controller_fmu, open_fmu):
    fmu = opened(open_fmu, controller_fmu, ADC)
    g, off, top = ADC["i_gain"], ADC["i_offset"], ADC["adc_range"]
    worst = 0.0
    currents = adc_currents()
    for k in range(0, len(currents) - 2, 3):
        batch = currents[k : k + 3]
        readings = step(fmu, batch)[:3]
        for i, reading in zip(batch, readings, strict=True):
            x = g * i + off
            assert reading == nearest_code(x, LSB, ADC["adc_bits"]), (i, x, reading)
            clamped = min(max(x, -top), top - LSB)
            worst = max(worst, abs(reading - clamped) / LSB)
            assert abs(reading - clamped) <= LSB / 2 * (1 + 1e-12)
            assert -top <= reading <= top - LSB
    print(f"\nADC, 12 bits +-20 A, {len(currents)} currents: largest |i_meas - clamp(g i + offset)| = {worst:.6f} LSB")


@pytest.mark.physics
def test_adc_property_any_resolution(controller_fmu, open_fmu):
    fmu = open_fmu(controller_fmu, initialize=False)

    @settings(max_examples=300, deadline=None)
    @given(
        i=st.floats(-40.0, 40.0),
        gain=st.floats(0.9, 1.1),
        offset=st.floats(-0.5, 0.5),
        bits=st.integers(1, 24),
        full_scale=st.floats(0.5, 50.0),
    )
    def check(i: float, gain: float, offset: float, bits: int, full_scale: float) -> None:
        fmu.reset()
        fmu.initialize(
            {"control_mode": 1, "i_gain": gain, "i_offset": offset, "adc_bits": bits, "adc_range": full_scale}
        )
        reading = step(fmu, (i, 0.0, 0.0))[0]
        lsb = 2 * full_scale / 2**bits
        x = gain * i + offset
        assert reading == nearest_code(x, lsb, bits)
        assert abs(reading - min(max(x, -full_scale), full_scale - lsb)) <= lsb / 2 * (1 + 1e-12)

    check()


@pytest.mark.physics
def test_without_quantisation_the_reading_is_only_saturated(controller_fmu, open_fmu):
    fmu = opened(open_fmu, controller_fmu, {"i_gain": 0.98, "i_offset": 0.02, "adc_range": 15.0})
    for i in [-20.0, -3.3, 0.0, 1.2345678, 14.9, 15.3, 40.0]:
        assert step(fmu, (i, i, i))[:3] == [min(max(0.98 * i + 0.02, -15.0), 15.0)] * 3


@pytest.mark.physics
def test_with_noise_the_adc_error_is_bounded_statistically(controller_fmu, open_fmu):
    sigma = 0.05  # about 5 LSB: the noise dithers the quantiser, so its mean error vanishes
    fmu = opened(open_fmu, controller_fmu, {**ADC, "i_noise_rms": sigma, "noise_seed": 11})
    true = 3.217
    readings = noise_run(fmu, N_SAMPLES // 3, true).ravel()
    error = readings - (ADC["i_gain"] * true + ADC["i_offset"])
    spread = math.sqrt(sigma**2 + LSB**2 / 12)
    assert abs(error.mean()) < 4 * spread / math.sqrt(error.size), error.mean()
    assert np.all(np.abs(error) <= LSB / 2 + 5 * sigma)  # 5 sigma: expected count 0.01 here
    codes = readings / LSB
    assert np.array_equal(codes, np.round(codes))  # every reading a code
    print(
        f"\nADC + noise {sigma} A: mean error {error.mean():+.2e} A "
        f"(bound {4 * spread / math.sqrt(error.size):.1e}), largest |error| {np.abs(error).max() / sigma:.2f} sigma"
    )


# ---------------------------------------------------------------- the noise


@pytest.mark.physics
def test_noise_is_white_gaussian_of_the_declared_rms(controller_fmu, open_fmu):
    fmu = opened(open_fmu, controller_fmu, {"i_noise_rms": SIGMA, "noise_seed": 2026})
    true = 3.0
    e = noise_run(fmu, N_SAMPLES, true) - true
    n = N_SAMPLES
    bound = 4 / math.sqrt(n)
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n - 1)
    print(f"\nnoise {SIGMA} A, {n} samples per phase:")
    for phase in range(3):
        x = e[:, phase]
        ratio = x.var(ddof=1) / SIGMA**2
        assert lo / (n - 1) <= ratio <= hi / (n - 1), ratio  # the 99.9 % chi-square interval
        assert abs(x.mean()) < 4 * SIGMA / math.sqrt(n)
        centred = x - x.mean()
        lags = [float(np.dot(centred[:-k], centred[k:]) / np.dot(centred, centred)) for k in range(1, 6)]
        assert max(map(abs, lags)) < bound, lags
        ks = stats.kstest(x / SIGMA, "norm")
        assert ks.pvalue > 1e-3, ks
        print(
            f"  phase {phase + 1}: variance ratio {ratio:.4f} (interval {lo / (n - 1):.4f}..{hi / (n - 1):.4f}), "
            f"lag 1..5 autocorrelations {', '.join(f'{r:+.4f}' for r in lags)} (bound {bound:.4f}), "
            f"KS p {ks.pvalue:.2f}"
        )
    cross = [float(np.corrcoef(e[:, a], e[:, b])[0, 1]) for a, b in [(0, 1), (0, 2), (1, 2)]]
    assert max(map(abs, cross)) < bound, cross  # the phases draw independent deviates
    print(f"  cross-correlations between phases 1-2, 1-3, 2-3: {', '.join(f'{r:+.4f}' for r in cross)}")


MASK64 = 2**64 - 1


def splitmix64_words(seed: int) -> list[int]:
    """The four xoshiro256** state words of a seed: splitmix64 of its 32 bits, written here from
    the published algorithm."""
    x, words = seed & 0xFFFFFFFF, []
    for _ in range(4):
        x = (x + 0x9E3779B97F4A7C15) & MASK64
        z = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        words.append(z ^ (z >> 31))
    return words


def normal_deviates(seed: int, count: int) -> list[float]:
    """xoshiro256** and Marsaglia's polar method, an independent implementation of the FMU's."""

    def rotl(x: int, k: int) -> int:
        return ((x << k) | (x >> (64 - k))) & MASK64

    s = splitmix64_words(seed)

    def uniform() -> float:
        result = (rotl((s[1] * 5) & MASK64, 7) * 9) & MASK64
        t = (s[1] << 17) & MASK64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
        return (result >> 11) * 2.0**-52 - 1.0

    out: list[float] = []
    while len(out) < count:
        u, v = uniform(), uniform()
        r2 = u * u + v * v
        if r2 >= 1.0 or r2 == 0.0:
            continue
        scale = math.sqrt(-2.0 * math.log(r2) / r2)
        out += [u * scale, v * scale]
    return out[:count]


@pytest.mark.physics
@pytest.mark.parametrize("seed", [0, 1, -1, 2**31 - 1])
def test_the_noise_is_the_seeded_xoshiro_polar_sequence(controller_fmu, open_fmu, seed):
    fmu = opened(open_fmu, controller_fmu, {"i_noise_rms": SIGMA, "noise_seed": seed})
    readings = noise_run(fmu, 500, 3.0).ravel()  # phase 1, 2, 3 of each period in turn
    assert list(readings) == [3.0 + SIGMA * z for z in normal_deviates(seed, readings.size)]


@pytest.mark.robustness
def test_a_restored_state_with_a_dead_generator_is_refused(controller_fmu, open_fmu):
    seed = 4242
    fmu = opened(open_fmu, controller_fmu, {"i_noise_rms": SIGMA, "noise_seed": seed})
    state = fmu.get_state()  # after initialization, before any draw: the seeded words
    blob = fmu.serialize_state(state)
    fmu.free_state(state)
    words = struct.pack("<4Q", *splitmix64_words(seed))
    assert blob.count(words) == 1
    dead = blob.replace(words, bytes(32))
    restored = fmu.deserialize_state(dead)
    with pytest.raises(FmuCallError) as error:
        fmu.set_state(restored)
    fmu.free_state(restored)
    assert any("corrupt" in m and "all zero" in m for m in error.value.messages), error.value.messages
    assert noise_run(fmu, 2).shape == (2, 3)  # the instance is left as it was, and steps


@pytest.mark.physics
def test_the_same_seed_gives_the_same_noise_and_another_seed_independent_noise(controller_fmu, open_fmu):
    params = {"i_noise_rms": SIGMA, "noise_seed": 5}
    first = noise_run(opened(open_fmu, controller_fmu, params), N_SAMPLES)
    again = noise_run(opened(open_fmu, controller_fmu, params), N_SAMPLES)
    other = noise_run(opened(open_fmu, controller_fmu, {**params, "noise_seed": 6}), N_SAMPLES)
    assert first.tobytes() == again.tobytes()  # bit for bit
    r = [np.corrcoef(first[:, k], other[:, k])[0, 1] for k in range(3)]
    assert max(map(abs, r)) < 4 / math.sqrt(N_SAMPLES), r
    print(f"\nseeds 5 and 6: cross-correlations {', '.join(f'{x:+.4f}' for x in r)}")


@pytest.mark.physics
def test_reset_restarts_the_noise_from_the_seed(controller_fmu, open_fmu):
    params = {"i_noise_rms": SIGMA, "noise_seed": -123}
    fmu = opened(open_fmu, controller_fmu, params)
    first = noise_run(fmu, 301)
    fmu.reset()
    fmu.initialize({"control_mode": 1, **params})
    assert noise_run(fmu, 301).tobytes() == first.tobytes()
    fmu.reset()
    fmu.initialize({"control_mode": 1, **params, "noise_seed": -124})
    assert not np.array_equal(noise_run(fmu, 301), first)


@pytest.mark.physics
def test_fmu_state_restores_the_generator_exactly(controller_fmu, open_fmu):
    fmu = opened(open_fmu, controller_fmu, {"i_noise_rms": SIGMA, "noise_seed": 77, "encoder_counts": 1024})
    theta = [0.4 + 41.9 * TS * k for k in range(1200)]
    for k in range(501):  # odd: three deviates a period leave one of a polar pair pending
        step(fmu, (3.0, 2.0, 1.0), theta[k], 41.9)
    state = fmu.get_state()
    blob = fmu.serialize_state(state)
    grid = fmu.grid

    def continuation() -> list[list[float]]:
        rows = []
        for k in range(501, 1200):
            rows.append(step(fmu, (3.0, 2.0, 1.0), theta[k], 41.9) + fmu.get_reals(OUTPUTS))
        return rows

    first = continuation()
    fmu.set_state(state)
    fmu.grid = grid
    second = continuation()
    restored = fmu.deserialize_state(blob)
    fmu.set_state(restored)
    fmu.grid = grid
    third = continuation()
    fmu.free_state(state)
    fmu.free_state(restored)
    assert first == second == third
    assert len({tuple(r[:3]) for r in first}) == len(first)  # the noise did go on


@pytest.mark.robustness
def test_a_serialized_state_of_another_layout_is_refused(controller_fmu, open_fmu):
    fmu = opened(open_fmu, controller_fmu)
    step(fmu)
    state = fmu.get_state()
    blob = fmu.serialize_state(state)
    fmu.free_state(state)
    magic, version, guid_length, payload = struct.unpack_from("<4I", blob)
    assert len(blob) == 16 + guid_length + payload
    # a layout 8 bytes shorter (as the one before the sensor chain was shorter), consistently declared
    shorter = struct.pack("<4I", magic, version, guid_length, payload - 8) + blob[16 : len(blob) - 8]
    with pytest.raises(FmuCallError) as error:
        fmu.deserialize_state(shorter)
    assert any("of another size" in m for m in error.value.messages), error.value.messages


# ---------------------------------------------------------------- the encoder


def edge(count: int, step_angle: float) -> float:
    """The angle of a count's edge as the FMU computes it: count * (2 pi / N) in doubles."""
    return count * step_angle


def angles(step_angle: float) -> list[float]:
    rng = np.random.default_rng(3)
    out = list(rng.uniform(-10.0, 10.0, 150)) + list(rng.uniform(-1e5, 1e5, 150)) + [0.0, -0.0]
    for c in [0, 1, -1, 2, -2, 999, -1000, 123456, -654321, 10**9, -(10**9)]:
        at = edge(c, step_angle)
        out += [at, math.nextafter(at, -math.inf), math.nextafter(at, math.inf)]
    return out


@pytest.mark.physics
@pytest.mark.parametrize("counts", [1, 360, 1024, 5000, 2**24])
def test_the_encoder_angle_is_the_count_edge_at_or_below_theta(controller_fmu, open_fmu, counts):
    fmu = opened(open_fmu, controller_fmu, {"encoder_counts": counts})
    step_angle = 2 * math.pi / counts
    for theta in angles(step_angle):
        measured = step(fmu, theta=theta)[3]
        count = round(measured / step_angle)
        assert measured == edge(count, step_angle)  # on an edge
        assert measured <= theta < edge(count + 1, step_angle), (theta, measured)  # the one at or below
        # the floor formula, decided in exact arithmetic on the double theta and step
        exact = math.floor(Fraction(theta) / Fraction(step_angle))
        near_edge = abs(theta - edge(exact, step_angle)) <= 4 * math.ulp(theta) or abs(
            edge(exact + 1, step_angle) - theta
        ) <= 4 * math.ulp(theta)
        assert count == exact or near_edge, (theta, count, exact)
        if theta == edge(count, step_angle):
            assert measured == theta


@pytest.mark.robustness
def test_an_angle_beyond_the_count_range_is_an_error_naming_theta(controller_fmu, open_fmu):
    fmu = opened(open_fmu, controller_fmu, {"encoder_counts": 2**24})
    step(fmu, theta=1e6)
    with pytest.raises(FmuCallError) as error:
        step(fmu, theta=1e12)
    assert any("theta = 1e+12 rad" in m and "encoder" in m for m in error.value.messages), error.value.messages


def constant_speed(fmu: Fmu, omega: float, theta0: float, periods: int, omega_input=None) -> np.ndarray:
    """theta = theta0 + omega t sampled every period (omega_input, default omega, as the omega
    input); returns theta_meas and omega_est of each period, shape (periods, 2)."""
    given_omega = omega if omega_input is None else omega_input
    return np.array([step(fmu, theta=theta0 + omega * k * TS, omega=given_omega)[3:] for k in range(periods)])


@pytest.mark.physics
@pytest.mark.parametrize("counts, omega", [(1024, 41.9), (4096, 83.8), (360, -20.0), (2**16, 300.0)])
def test_the_m_method_estimate_is_within_one_count_per_period(controller_fmu, open_fmu, counts, omega):
    fmu = opened(open_fmu, controller_fmu, {"encoder_counts": counts})
    step_angle = 2 * math.pi / counts
    one_count = step_angle / TS
    theta0 = 123.456 if omega > 0 else -7.0
    rows = constant_speed(fmu, omega, theta0, 2000)
    assert rows[0, 1] == omega  # the first period takes the omega input (the start rule)
    estimate = rows[1:, 1]
    worst = np.abs(estimate - omega).max()
    assert worst < one_count * (1 + 1e-9), (worst, one_count)
    # independently: the count difference of the floor formula over each period / Ts
    count = np.array([math.floor(Fraction(theta0 + omega * k * TS) / Fraction(step_angle)) for k in range(2000)])
    assert np.allclose(estimate, np.diff(count) * step_angle / TS, rtol=1e-12, atol=0.0)
    print(
        f"\nencoder {counts} counts, {omega} rad/s: largest |omega_est - omega| {worst:.4g} rad/s "
        f"= {worst / one_count:.3f} count/period"
    )


@pytest.mark.physics
def test_the_mean_estimate_over_whole_counts_is_the_true_speed(controller_fmu, open_fmu):
    counts, periods, moved = 1024, 1000, 700
    step_angle = 2 * math.pi / counts
    omega = moved * step_angle / (periods * TS)  # exactly `moved` counts in `periods` periods
    fmu = opened(open_fmu, controller_fmu, {"encoder_counts": counts})
    rows = constant_speed(fmu, omega, 0.5 * step_angle, periods + 1)  # start mid-count
    mean = rows[1:, 1].mean()
    assert mean == pytest.approx(omega, rel=1e-12)
    print(f"\nmean of the M-method estimate over {moved} counts: {mean!r} rad/s, true {omega!r} rad/s")


@pytest.mark.physics
def test_the_speed_filter_has_the_first_order_response(controller_fmu, open_fmu):
    counts, tau = 4096, 2e-3
    step_angle = 2 * math.pi / counts
    omega = 5 * step_angle / TS  # five counts a period: the unfiltered estimate is exact
    fmu = opened(open_fmu, controller_fmu, {"encoder_counts": counts, "speed_filter_tau": tau})
    periods = 300  # 15 tau
    rows = constant_speed(fmu, omega, 0.5 * step_angle, periods, omega_input=0.0)  # estimate starts at 0
    t = np.arange(periods) * TS
    expected = omega * (1 - np.exp(-t / tau))
    worst = np.abs(rows[:, 1] - expected).max()
    assert worst < 1e-9 * omega, worst
    assert abs(rows[-1, 1] - omega) < 1e-6 * omega  # settled
    print(f"\nspeed filter tau {tau} s: largest deviation from omega (1 - exp(-t/tau)) {worst:.2e} rad/s")


@pytest.mark.physics
def test_the_speed_filter_on_a_ragged_estimate_follows_its_recursion(controller_fmu, open_fmu):
    counts, tau, omega = 1024, 5e-4, 41.9
    step_angle = 2 * math.pi / counts
    fmu = opened(open_fmu, controller_fmu, {"encoder_counts": counts, "speed_filter_tau": tau})
    rows = constant_speed(fmu, omega, 1.0, 400)
    alpha = 1 - math.exp(-TS / tau)
    estimate = omega
    worst = 0.0
    for k in range(1, 400):
        m = (
            math.floor((1.0 + omega * k * TS) / step_angle) - math.floor((1.0 + omega * (k - 1) * TS) / step_angle)
        ) * (step_angle / TS)
        estimate += alpha * (m - estimate)
        worst = max(worst, abs(rows[k, 1] - estimate))
    assert worst < 1e-9 * omega, worst
    # filtered, the ragged estimate keeps much closer to the true speed than one count a period
    assert np.abs(rows[200:, 1] - omega).max() < 0.5 * step_angle / TS


# ---------------------------------------------------------------- what the controller uses


@pytest.mark.physics
@pytest.mark.parametrize("method", [1, 2, 3, 4])
def test_the_controller_acts_on_the_readings_it_reports(controller_fmu, open_fmu, method):
    """A controller with a sensor chain, and an ideal one given that chain's readings as its true
    inputs, decide alike, bit for bit."""
    sensors = {
        **ADC,
        "i_noise_rms": 0.05,
        "noise_seed": 3,
        "encoder_counts": 2048,
        "speed_filter_tau": 3e-4,
    }
    real = open_fmu(controller_fmu, {"method": method, **sensors}, instance_name="real")
    ideal = open_fmu(controller_fmu, {"method": method}, instance_name="ideal")
    for k in range(120):
        theta = math.radians(15.0 + 0.24 * k)
        inputs = {"i[1]": 5.0 * math.exp(-0.02 * k), "i[2]": 0.1 * k, "i[3]": 0.0, "omega_ref": 45.0}
        real.set({**inputs, "theta": theta, "omega": 41.9})
        real.do_step(TS)
        used = real.get_reals(SENSED)
        ideal.set({**inputs, **dict(zip([*CURRENTS, "theta", "omega"], used, strict=True))})
        ideal.do_step(TS)
        assert real.get_reals(OUTPUTS) == ideal.get_reals(OUTPUTS), k
        assert real.get_integers(INTEGER_OUTPUTS) == ideal.get_integers(INTEGER_OUTPUTS), k


@pytest.mark.physics
def test_the_fmi3_build_senses_as_the_fmi2_build(controller_fmu, open_fmu):
    """The FMI 3.0 twin, from the same core: the same readings and decisions bit for bit, and its
    FMU state restores the generator and the encoder as well."""
    path3 = fmu3_path("DPTCController")
    if not path3.is_file():
        pytest.skip(f"{path3} is missing: build it with build_fmu.py DPTCController --fmi 3")
    sensors = {**ADC, "i_noise_rms": 0.05, "noise_seed": 9, "encoder_counts": 2048, "speed_filter_tau": 3e-4}
    two = open_fmu(controller_fmu, sensors)
    three = open_member(path3, "three")
    try:
        three.initialize({"control_mode": 1, **sensors})
        theta = [0.3 + 41.9 * TS * k for k in range(400)]
        rows2 = [step(two, (3.0, 2.0, 1.0), theta[k], 41.9) + two.get_reals(OUTPUTS) for k in range(400)]
        rows3 = []
        for k in range(201):
            rows3.append(step(three, (3.0, 2.0, 1.0), theta[k], 41.9) + three.get_reals(OUTPUTS))
        state, grid = three.get_state(), three.grid
        rest = [step(three, (3.0, 2.0, 1.0), theta[k], 41.9) + three.get_reals(OUTPUTS) for k in range(201, 400)]
        three.set_state(state)
        three.grid = grid
        again = [step(three, (3.0, 2.0, 1.0), theta[k], 41.9) + three.get_reals(OUTPUTS) for k in range(201, 400)]
        three.free_state(state)
    finally:
        three.close()
    assert rows3 + rest == rows2
    assert again == rest


# ---------------------------------------------------------------- the defaults


def drive_inputs(k: int) -> dict[str, float]:
    """A deterministic input sequence through commutations, speed loop active."""
    return {
        "i[1]": 5.0 * math.exp(-0.02 * k) + 0.3 * math.sin(0.7 * k),
        "i[2]": 0.1 * (k % 60),
        "i[3]": max(0.0, 2.0 - 0.05 * k),
        "theta": math.radians(15.0 + 0.3 * k) - 3.0,
        "omega": 41.9 + 0.01 * k,
        "omega_ref": 45.0,
        "T_ref_in": 5.0,
    }


def default_run(fmu: Fmu, steps: int = 300) -> list[list[float]]:
    rows = []
    for k in range(steps):
        fmu.set(drive_inputs(k))
        fmu.do_step(TS)
        rows.append(fmu.get_reals(OUTPUTS) + [float(v) for v in fmu.get_integers(INTEGER_OUTPUTS)])
    return rows


# Neutral settings: no noise whatever the seed, a saturation never reached, a filter without an
# encoder. Each must leave every output as the defaults do.
NEUTRAL = [
    {"noise_seed": 987654321},
    {"adc_range": 1e6},
    {"speed_filter_tau": 0.5},
    {"i_gain": 1.0, "i_offset": 0.0, "i_noise_rms": 0.0, "adc_bits": 0, "encoder_counts": 0},
]


@pytest.mark.physics
@pytest.mark.parametrize("method", [1, 2, 3, 4])
def test_neutral_sensor_settings_change_no_output(controller_fmu, open_fmu, method):
    reference = default_run(open_fmu(controller_fmu, {"method": method}))
    for neutral in NEUTRAL:
        assert default_run(open_fmu(controller_fmu, {"method": method, **neutral})) == reference, neutral


def baseline_fmu() -> Path | None:
    """The controller FMU from before the sensor chain, to compare with (SRM_COSIM_BASELINE_CONTROLLER)."""
    given_path = os.environ.get("SRM_COSIM_BASELINE_CONTROLLER")
    return Path(given_path) if given_path else None


@pytest.mark.physics
@pytest.mark.parametrize("method", [1, 2, 3, 4])
@pytest.mark.parametrize("control_mode", [0, 1])
def test_the_defaults_reproduce_the_controller_before_the_sensor_chain(controller_fmu, open_fmu, method, control_mode):
    baseline = baseline_fmu()
    if baseline is None or not baseline.is_file():
        pytest.skip("set SRM_COSIM_BASELINE_CONTROLLER to a DPTCController.fmu built before the sensor chain")
    parameters = {"method": method, "control_mode": control_mode}
    old = default_run(open_fmu(baseline, parameters, instance_name="before"))
    new = default_run(open_fmu(controller_fmu, parameters, instance_name="now"))
    assert new == old
    assert len({tuple(r) for r in new}) > 100  # the outputs did change along the way


# ---------------------------------------------------------------- parameter checks


@pytest.mark.robustness
@pytest.mark.parametrize(
    "parameters, named, said",
    [
        ({"adc_bits": -1}, "adc_bits", "= -1 must be within 0..24"),
        ({"adc_bits": 25}, "adc_bits", "= 25 must be within 0..24"),
        ({"adc_range": -1.0}, "adc_range", "= -1 A must be >= 0"),
        ({"adc_bits": 12, "adc_range": 0.0}, "adc_range", "= 0 A must be > 0 when adc_bits > 0"),
        ({"i_noise_rms": -0.1}, "i_noise_rms", "= -0.1 A must be >= 0 and finite"),
        ({"i_gain": 0.0}, "i_gain", "= 0 must be > 0"),
        ({"i_gain": -1.0}, "i_gain", "= -1 must be > 0"),
        ({"encoder_counts": -1}, "encoder_counts", "= -1 must be within 0..16777216"),
        ({"encoder_counts": 2**24 + 1}, "encoder_counts", "= 16777217 must be within 0..16777216"),
        ({"speed_filter_tau": -1e-3}, "speed_filter_tau", "= -0.001 s must be >= 0"),
    ],
)
def test_invalid_sensor_parameters_are_rejected_naming_the_parameter(controller_fmu, open_fmu, parameters, named, said):
    with pytest.raises(FmuCallError) as error:
        open_fmu(controller_fmu, parameters)
    text = "\n".join(error.value.messages)
    assert error.value.function == "fmi2ExitInitializationMode"
    assert f"parameter '{named}' {said}" in text, text


@pytest.mark.robustness
def test_the_limits_of_the_sensor_parameters_are_accepted(controller_fmu, open_fmu):
    fmu = opened(open_fmu, controller_fmu, {"adc_bits": 24, "adc_range": 1e-3, "encoder_counts": 2**24})
    assert step(fmu, (5e-4, 0.0, -1.0), theta=1.0)[:3] == [nearest_code(5e-4, 2e-3 / 2**24, 24), 0.0, -1e-3]


@pytest.mark.robustness
def test_a_filter_without_an_encoder_is_a_warning(controller_fmu, open_fmu):
    fmu = opened(open_fmu, controller_fmu, {"speed_filter_tau": 1e-3})
    assert any("'speed_filter_tau'" in m and "no effect" in m for m in fmu.messages), fmu.messages
