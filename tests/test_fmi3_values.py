"""fmi/values.py against a fake FMI 3.0 library of known contents: its fmi3Get<T> / fmi3Set<T>
are ctypes callbacks over typed arrays, so every conversion the scalar view makes (Float32,
integer and Boolean variables, array elements by index, the unfed elements of an array input
kept) is checked against what the "FMU" stores, computed independently with numpy."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from srm_cosim.fmi.flat import Element
from srm_cosim.fmi.values import CTYPES, Fmi3Values

ARRAY_CALL = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, ctypes.c_void_p, ctypes.c_size_t
)


class FakeLibrary:
    """fmi3Get<T> / fmi3Set<T> over `store` (value reference -> numpy array of the type)."""

    def __init__(self, store: dict[int, np.ndarray]):
        self.store, self.calls = store, []
        self._keep = []
        for kind, ctype in CTYPES.items():
            for verb in ("Get", "Set"):
                function = ARRAY_CALL(self._make(verb, ctype))
                self._keep.append(function)
                setattr(self, f"fmi3{verb}{kind}", function)

    def _make(self, verb: str, ctype):
        def call(instance, vrs, nvr, values, nvalues):
            self.calls.append((verb, [vrs[j] for j in range(nvr)]))
            buffer = (ctype * nvalues).from_address(values)
            at = 0
            for j in range(nvr):
                stored = self.store[vrs[j]]
                if verb == "Get":
                    for k, v in enumerate(stored.tolist()):
                        buffer[at + k] = v
                else:
                    stored[:] = [buffer[at + k] for k in range(len(stored))]
                at += len(stored)
            return 0 if at == nvalues else 3

        return call


@pytest.fixture
def fake():
    store = {
        1: np.array([1.5], dtype=np.float64),  # x: Float64 scalar
        2: np.array([0.1], dtype=np.float32),  # y: Float32 scalar
        3: np.array([7], dtype=np.int16),  # n: Int16 scalar
        4: np.array([True, False, True]),  # flags: Boolean array
        5: np.array([10.0, 20.0, 30.0]),  # u: Float64 array input
    }
    elements = {
        1: Element(1, 0, 1, "Float64", "x"),
        2: Element(2, 0, 1, "Float32", "y"),
        3: Element(3, 0, 1, "Int16", "n"),
        **{10 + k: Element(4, k, 3, "Boolean", "flags") for k in range(3)},
        **{20 + k: Element(5, k, 3, "Float64", "u") for k in range(3)},
    }
    starts = {20: "10.0", 21: "20.0", 22: "30.0"}
    notes: list[str] = []
    library = FakeLibrary(store)
    return library, Fmi3Values(library, elements, starts, notes.append), notes


def _get(values, refs, integers=False):
    out = (ctypes.c_int32 if integers else ctypes.c_double) * len(refs)
    buffer = out()
    status = values.get(None, refs, ctypes.addressof(buffer), integers=integers)
    return status, list(buffer)


def _set(values, refs, given):
    buffer = (ctypes.c_double * len(refs))(*given)
    return values.set(None, refs, ctypes.addressof(buffer))


def test_values_of_every_type_come_back_as_the_fmu_holds_them(fake):
    library, values, _ = fake
    status, got = _get(values, [2, 1, 21, 20])  # a Float32, a Float64, array elements out of order
    assert status == 0 and got == [float(np.float32(0.1)), 1.5, 20.0, 10.0]
    status, got = _get(values, [12, 3, 10, 11], integers=True)
    assert status == 0 and got == [1, 7, 1, 0]
    assert ("Get", [4]) in library.calls  # the Boolean array is read whole, once


def test_a_set_converts_and_keeps_the_unfed_elements_of_an_array(fake):
    library, values, notes = fake
    assert _set(values, [22, 2, 3], [33.0, 0.3, 9.0]) == 0
    assert library.store[5].tolist() == [10.0, 20.0, 33.0]  # elements 1 and 2 kept at their start values
    assert library.store[2][0] == np.float32(0.3)  # rounded to the Float32 nearest
    assert library.store[3][0] == 9
    assert _set(values, [20], [-1.0]) == 0
    assert library.store[5].tolist() == [-1.0, 20.0, 33.0]  # the last set of element 3 is kept
    assert _set(values, [3], [2.5]) == 3 and "Int16 input was given a value that is not a whole number" in notes[-1]


def test_an_integer_outside_int32_is_an_error_with_a_message(fake):
    library, values, notes = fake
    library.store[3] = np.array([2**31], dtype=np.int64)
    values.elements[3] = Element(3, 0, 1, "Int64", "n")
    values._plans.clear()
    status, _ = _get(values, [3], integers=True)
    assert status == 3 and "outside the int32 range" in notes[-1]


def test_float64_scalars_are_one_direct_call(fake):
    library, values, _ = fake
    status, got = _get(values, [1])
    assert status == 0 and got == [1.5] and library.calls == [("Get", [1])]
    assert values.plan((1,)).direct is not None and values.plan((1, 2)).direct is None
