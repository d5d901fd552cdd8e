"""compare at the edge of every tolerance it applies (strict: atol and rtol; tube: the value
half-width dy and the time half-width dt): a deviation of half the tolerance passes, one of twice
the tolerance fails. A tolerance that silently grew (1000x, or only 2x) fails these tests."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from srm_cosim.traces.compare import Options, compare_traces

H = 1e-4
T = np.arange(401) * H
EDGE = (0.5, 2.0)  # half the tolerance passes, twice fails

magnitudes = st.floats(1e-3, 1e3)
widths = st.floats(1e-12, 1e-1)
points = st.integers(0, len(T) - 1)
signs = st.sampled_from((-1.0, 1.0))


def _reference(scale: float) -> np.ndarray:
    """A signal of magnitude about `scale` that crosses no zero (rtol acts on |y_ref|)."""
    return scale * (1.5 + np.sin(2 * np.pi * 50.0 * T))


def _verdicts(reference: np.ndarray, deviation: np.ndarray, options: Options, mode: str) -> list[bool]:
    return [
        compare_traces({"time": T, "y": reference + f * deviation}, {"time": T, "y": reference}, options, mode).passed
        for f in EDGE
    ]


def _at(k: int, values: np.ndarray) -> np.ndarray:
    """The deviation `values` at point k only, zero elsewhere."""
    out = np.zeros_like(T)
    out[k] = values[k]
    return out


@settings(max_examples=60, deadline=None)
@given(scale=magnitudes, atol=widths, k=points, sign=signs)
def test_strict_atol_edge(scale, atol, k, sign):
    reference = _reference(scale)
    options = Options(strict=[("y", atol, 0.0)])
    assert _verdicts(reference, _at(k, np.full_like(T, sign * atol)), options, "strict") == [True, False]


@settings(max_examples=60, deadline=None)
@given(scale=magnitudes, rtol=widths, k=points, sign=signs)
def test_strict_rtol_edge(scale, rtol, k, sign):
    reference = _reference(scale)
    options = Options(strict=[("y", 0.0, rtol)])
    assert _verdicts(reference, _at(k, sign * rtol * np.abs(reference)), options, "strict") == [True, False]


@settings(max_examples=60, deadline=None)
@given(scale=magnitudes, atol=widths, rtol=widths, k=points, sign=signs)
def test_strict_atol_plus_rtol_edge(scale, atol, rtol, k, sign):
    """The two add: |y - y_ref| <= atol + rtol |y_ref|, not the larger of the two."""
    reference = _reference(scale)
    options = Options(strict=[("y", atol, rtol)])
    deviation = _at(k, sign * (atol + rtol * np.abs(reference)))
    assert _verdicts(reference, deviation, options, "strict") == [True, False]


@settings(max_examples=60, deadline=None)
@given(scale=magnitudes, dy=widths, k=points, sign=signs)
def test_tube_value_half_width_edge(scale, dy, k, sign):
    """With dt = 0 the band is y_ref +- dy at every point."""
    reference = _reference(scale)
    options = Options(tube=[("y", 0.0, dy)])
    assert _verdicts(reference, _at(k, np.full_like(T, sign * dy)), options, "tube") == [True, False]


@settings(max_examples=40, deadline=None)
@given(steps=st.integers(1, 20), slope=st.floats(1e-2, 1e4), fine=st.sampled_from((1, 3)))
def test_tube_time_half_width_edge(steps, slope, fine):
    """A ramp that starts late by half the time half-width stays inside the band; late by twice
    it leaves it. The result has its own (here also finer) time grid, as the tube allows; dy is
    far below what the shift does (slope * dt)."""
    dt = steps * H
    dy = 1e-3 * slope * dt
    reference = slope * T
    options = Options(tube=[("y", dt, dy)])
    t = np.arange((len(T) - 1) * fine + 1) * (H / fine)
    verdicts = [
        compare_traces(
            {"time": t, "y": slope * np.maximum(t - f * dt, 0.0)}, {"time": T, "y": reference}, options, "tube"
        ).passed
        for f in EDGE
    ]
    assert verdicts == [True, False]


@settings(max_examples=40, deadline=None)
@given(steps=st.integers(1, 20), sign=signs)
def test_tube_time_half_width_edge_at_a_step(steps, sign):
    """A switching edge (a duty from 0 to 1) late or early by half dt passes; by twice dt fails."""
    dt = steps * H
    edge = 0.02
    reference = (T >= edge).astype(float)
    options = Options(tube=[("y", dt, 1e-9)])
    verdicts = [
        compare_traces(
            {"time": T, "y": (T >= edge + sign * f * dt - 1e-12).astype(float)},
            {"time": T, "y": reference},
            options,
            "tube",
        ).passed
        for f in EDGE
    ]
    assert verdicts == [True, False]
