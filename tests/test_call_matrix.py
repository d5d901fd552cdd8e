"""The whole FMI 2.0 Co-Simulation call-sequence matrix, generated from the standard's table:
every fmi2 function called in every state of the state machine, for every FMU of the project.

STANDARD below is the table of FMI 2.0.4 section 4.2.4 (which functions may be called in which
state). The test derives each case from it: an allowed call succeeds and leaves the instance in
the state the standard's transitions give; a forbidden one returns fmi2Error, logs a message
naming the function and leaves the instance where it was (the call changed nothing); every
instance is usable afterwards (fmi2Reset, initialize, step). Then the argument faults: NULL
pointers, nvr = 0, unknown value references, the wrong type, parameters after initialization,
and doStep with a negative, zero, NaN, too small or mismatched step or time. Runs again on the
ASan+UBSan build (make test-sanitize), where a stray read or write is a failure too."""

from __future__ import annotations

import ctypes
import math

import pytest

from fmi_raw import DISCARD, ERROR, FATAL, OK, PENDING, WARNING, Library, RawInstance, vrs
from srm_cosim import locations

pytestmark = pytest.mark.robustness

FMUS = ["SRMPlant", "DPTCController", "Probe", "HysteresisController", "AngleProbe"]

# The states of the FMI 2.0 CS state machine, and the standard's table: where each function may be
# called (FMI 2.0.4 section 4.2.4; the same masks as the FMI Reference FMUs' fmi2 layer).
STATES = [
    "start",
    "instantiated",
    "initializationMode",
    "stepComplete",
    "stepInProgress",
    "stepFailed",
    "stepCanceled",
    "terminated",
    "error",
    "fatal",
]
_ALL_BUT_START = {"instantiated", "initializationMode", "stepComplete", "stepInProgress", "stepFailed"}
_ALL_BUT_START |= {"stepCanceled", "terminated", "error"}
_FREE = _ALL_BUT_START - {"stepInProgress"}
_GET = {"initializationMode", "stepComplete", "stepFailed", "stepCanceled", "terminated", "error"}
_SET = {"instantiated", "initializationMode", "stepComplete"}
_STATUS = {"stepComplete", "stepInProgress", "stepFailed", "terminated"}
STANDARD: dict[str, set[str]] = {
    "fmi2SetDebugLogging": _ALL_BUT_START,
    "fmi2Instantiate": {"start"},
    "fmi2FreeInstance": _FREE,
    "fmi2SetupExperiment": {"instantiated"},
    "fmi2EnterInitializationMode": {"instantiated"},
    "fmi2ExitInitializationMode": {"initializationMode"},
    "fmi2Terminate": {"stepComplete", "stepFailed"},
    "fmi2Reset": _FREE,
    **{f"fmi2Get{t}": _GET for t in ("Real", "Integer", "Boolean", "String")},
    **{f"fmi2Set{t}": _SET for t in ("Real", "Integer", "Boolean", "String")},
    **{
        f: _FREE
        for f in (
            "fmi2GetFMUstate",
            "fmi2SetFMUstate",
            "fmi2FreeFMUstate",
            "fmi2SerializedFMUstateSize",
            "fmi2SerializeFMUstate",
            "fmi2DeSerializeFMUstate",
        )
    },
    "fmi2GetDirectionalDerivative": _GET,
    "fmi2SetRealInputDerivatives": _SET,
    "fmi2GetRealOutputDerivatives": _GET - {"initializationMode"},
    "fmi2DoStep": {"stepComplete"},
    "fmi2CancelStep": {"stepInProgress"},
    **{f"fmi2Get{t}Status": _STATUS for t in ("", "Real", "Integer", "Boolean", "String")},
}
# Where our FMUs are more lenient than the table, on purpose (docs/robustness.md): values can be
# read right after instantiation (start values and the outputs they give; importers and the FMU
# Compliance Checker do it), and fmi2Terminate after an error is tolerated (some importers call it
# on their way out; the instance stays in the error state).
LENIENT: dict[str, set[str]] = {
    **{f"fmi2Get{t}": {"instantiated"} for t in ("Real", "Integer", "Boolean", "String")},
    "fmi2Terminate": {"error"},
}
# Capabilities our FMUs declare false: the call is refused with "not supported" wherever it is made.
UNSUPPORTED = {"fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"}
# The state an allowed call leads to, where it is not the state it was made in.
TRANSITIONS = {
    ("fmi2EnterInitializationMode", "instantiated"): "initializationMode",
    ("fmi2ExitInitializationMode", "initializationMode"): "stepComplete",
    ("fmi2Terminate", "stepComplete"): "terminated",
    **{("fmi2Reset", s): "instantiated" for s in _FREE},
}
# The states an instance of ours can be in: it steps synchronously (canRunAsynchronuously is
# false: no stepInProgress, hence no stepCanceled), never returns fmi2Discard from a step (no
# stepFailed) nor fmi2Fatal (test_no_call_returns_pending_discard_from_a_step_or_fatal).
REACHABLE = ["instantiated", "initializationMode", "stepComplete", "terminated", "error"]
INSTANCE_FUNCTIONS = [f for f in STANDARD if f != "fmi2Instantiate"]


def fmu_file(model: str):
    return locations.fmu_path(model) if model in locations.MODELS else locations.test_fmu_path(model)


_LIBRARIES: dict[str, Library] = {}


def library(model: str) -> Library:
    path = fmu_file(model)
    if not path.is_file():
        pytest.fail(f"{path} is missing: run `make fmus` and the test FMUs (make test) first")
    key = str(path)
    if key not in _LIBRARIES:
        _LIBRARIES[key] = Library.load(path)
    return _LIBRARIES[key]


def settable(lib: Library, type_: str, state: str):
    """A variable of the type the standard lets an importer set in `state`, or None."""
    for v in lib.variables:
        if v.type != type_:
            continue
        if v.causality == "input" or (
            v.causality == "parameter" and (state != "stepComplete" or v.variability == "tunable")
        ):
            return v
    return None


def readable(lib: Library, type_: str):
    return lib.first(type_)


CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int, "String": ctypes.c_char_p}


def good_call(inst: RawInstance, function: str, state: str) -> int:
    """`function` with valid arguments, as a conforming importer would call it in `state`."""
    lib = inst.lib
    if function == "fmi2SetDebugLogging":
        return inst.call(function, 1, 0, None)
    if function == "fmi2SetupExperiment":
        return inst.setup()
    if function in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset"):
        return inst.call(function)
    if function == "fmi2CancelStep":
        return inst.call(function)
    for t in ("Real", "Integer", "Boolean", "String"):
        if function == f"fmi2Get{t}":
            v = readable(lib, t)
            out = (CTYPE[t] * 1)()
            return inst.call(function, vrs(v.vr), 1, out) if v else inst.call(function, None, 0, None)
        if function == f"fmi2Set{t}":
            v = settable(lib, t, state)
            if v is None:
                return inst.call(function, None, 0, None)
            if t == "Real":
                value: object = float(v.start or 0.0)
            elif t == "Integer":
                value = int(v.start or 0)
            elif t == "Boolean":
                value = int(str(v.start).lower() in ("true", "1"))
            else:
                value = str(v.start or "").encode()
            return inst.call(function, vrs(v.vr), 1, (CTYPE[t] * 1)(value))
    if function in ("fmi2GetFMUstate",):
        state_ = ctypes.c_void_p()
        status = inst.call(function, ctypes.byref(state_))
        inst.call("fmi2FreeFMUstate", ctypes.byref(state_))
        return status
    if function in ("fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate"):
        state_ = ctypes.c_void_p()
        assert inst.call("fmi2GetFMUstate", ctypes.byref(state_)) == OK
        try:
            if function == "fmi2SetFMUstate":
                return inst.call(function, state_)
            if function == "fmi2FreeFMUstate":
                return inst.call(function, ctypes.byref(state_))
            size = ctypes.c_size_t()
            status = inst.call("fmi2SerializedFMUstateSize", state_, ctypes.byref(size))
            if function == "fmi2SerializedFMUstateSize":
                return status
            buf = (ctypes.c_char * size.value)()
            return inst.call(function, state_, buf, size.value)
        finally:
            if state_:
                inst.call("fmi2FreeFMUstate", ctypes.byref(state_))
    if function == "fmi2DeSerializeFMUstate":
        blob = serialized(inst)
        state_ = ctypes.c_void_p()
        status = inst.call(function, blob, len(blob), ctypes.byref(state_))
        if state_:
            inst.call("fmi2FreeFMUstate", ctypes.byref(state_))
        return status
    if function == "fmi2GetDirectionalDerivative":
        out = (ctypes.c_double * 1)()
        known = (ctypes.c_double * 1)(1.0)
        v = lib.first("Real")
        return inst.call(function, vrs(v.vr), 1, vrs(v.vr), 1, known, out)
    if function in ("fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"):
        v = lib.first("Real")
        return inst.call(function, vrs(v.vr), 1, (ctypes.c_int * 1)(1), (ctypes.c_double * 1)())
    if function == "fmi2DoStep":
        return inst.step()
    if function.endswith("Status"):
        kind = {"fmi2GetRealStatus": 2, "fmi2GetBooleanStatus": 3}.get(function, 0)
        out = {"fmi2GetRealStatus": ctypes.c_double, "fmi2GetStringStatus": ctypes.c_char_p}.get(
            function, ctypes.c_int
        )()
        return inst.call(function, kind, ctypes.byref(out))
    raise AssertionError(f"no call written for {function}")


def serialized(inst: RawInstance) -> bytes:
    state = ctypes.c_void_p()
    assert inst.call("fmi2GetFMUstate", ctypes.byref(state)) == OK
    size = ctypes.c_size_t()
    inst.call("fmi2SerializedFMUstateSize", state, ctypes.byref(size))
    buf = (ctypes.c_char * size.value)()
    assert inst.call("fmi2SerializeFMUstate", state, buf, size.value) == OK
    inst.call("fmi2FreeFMUstate", ctypes.byref(state))
    return bytes(buf)


def assert_usable(inst: RawInstance) -> None:
    """Whatever happened, fmi2Reset brings the instance back and it initializes and steps."""
    lib = inst.lib
    assert inst.call("fmi2Reset") == OK, lib.messages
    inst.time = 0.0
    assert inst.call_state() == "instantiated"
    inst.drive_to("stepComplete")
    assert inst.step() == OK and inst.step() == OK, lib.messages


def expectation(function: str, state: str) -> str:
    if function in UNSUPPORTED:
        return "unsupported"
    if state in STANDARD[function] or state in LENIENT.get(function, set()):
        return "allowed"
    return "forbidden"


def test_the_table_covers_every_function_and_state():
    """The matrix below is generated from STANDARD: it names every fmi2 CS function (the FMI 2
    headers' list) and only states of the state machine."""
    from fmpy.fmi2 import FMU2Slave

    assert {f for f in STANDARD} >= {n for n in dir(FMU2Slave) if n.startswith("fmi2")} - {
        "fmi2GetTypesPlatform",
        "fmi2GetVersion",
    }
    assert all(states <= set(STATES) for states in STANDARD.values())
    assert len(INSTANCE_FUNCTIONS) == 31  # fmi2Instantiate, GetVersion and GetTypesPlatform aside


@pytest.mark.parametrize("state", REACHABLE)
@pytest.mark.parametrize("model", FMUS)
def test_every_function_in_every_state(model, state):
    lib = library(model)
    problems = []
    for function in INSTANCE_FUNCTIONS:
        inst = lib.instantiate()
        try:
            inst.drive_to(state)
            lib.messages.clear()
            expected = expectation(function, state)
            if function == "fmi2FreeInstance":
                inst.free()  # allowed in every reachable state; a crash or a leak (ASan) is the failure
                continue
            status = good_call(inst, function, state)
            after = inst.call_state()
            said = " | ".join(lib.messages)
            case = f"{function} in {state}: status {status}, now {after}, said {said!r}"
            if expected == "allowed":
                ok = status in (OK, WARNING) or (function.endswith("Status") and status == DISCARD)
                if not ok or after != TRANSITIONS.get((function, state), state):
                    problems.append(f"allowed, but {case}")
            else:
                why = "not supported" if expected == "unsupported" else "illegal call sequence"
                if status != ERROR or after != state or not any(function in m and why in m for m in lib.messages):
                    problems.append(f"{expected}: expected fmi2Error, '{why}' and state {state}; {case}")
            assert_usable(inst)
        finally:
            inst.free()
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("model", FMUS)
def test_without_an_instance_every_function_fails_cleanly(model):
    """The start state: no instance. fmi2Instantiate is the only call with an effect; every other
    function given a NULL instance returns fmi2Error (fmi2FreeInstance(NULL) does nothing)."""
    lib = library(model)
    assert lib.fmi2GetVersion() == b"2.0" and lib.fmi2GetTypesPlatform() == b"default"
    fake = RawInstance(lib, None)
    for function in INSTANCE_FUNCTIONS:
        if function == "fmi2FreeInstance":
            lib.fmi2FreeInstance(None)
            continue
        args = {
            "fmi2SetupExperiment": (0, 0.0, 0.0, 0, 0.0),
            "fmi2DoStep": (0.0, 1e-4, 1),
            "fmi2SetDebugLogging": (0, 0, None),
        }.get(function)
        if args is None:
            argtypes = getattr(lib.lib, function).argtypes[1:]
            args = tuple(0 if t in (ctypes.c_size_t, ctypes.c_int) else None for t in argtypes)
        assert fake.call(function, *args) == ERROR, function
    # and a bad fmi2Instantiate: wrong GUID, NULL callbacks, model exchange, no name
    cb = ctypes.addressof(lib.callbacks)
    res = lib.resources.encode()
    guid = lib.guid.encode()
    for args in [
        (b"x", 1, b"{wrong}", res, cb, 0, 0),
        (b"x", 1, None, res, cb, 0, 0),
        (b"x", 1, guid, res, None, 0, 0),
        (b"x", 0, guid, res, cb, 0, 0),
        (None, 1, guid, res, cb, 0, 0),
        (b"", 1, guid, res, cb, 0, 0),
    ]:
        assert not lib.fmi2Instantiate(*args), args


def _sample_vars(lib: Library):
    real_out = lib.first("Real", "output")
    integer = lib.first("Integer")
    max_vr = max(v.vr for v in lib.variables)
    return real_out, integer, max_vr


def argument_faults(lib: Library):
    """(label, state, call) of every argument fault: each must give fmi2Error and a message."""
    real_out, integer, max_vr = _sample_vars(lib)
    real_param_fixed = lib.first("Real", "parameter", "fixed")
    h = lib.step
    d1 = (ctypes.c_double * 1)()
    i1 = (ctypes.c_int * 1)()
    faults = []
    for state in ("initializationMode", "stepComplete"):
        for t, buf in (("Real", d1), ("Integer", i1), ("Boolean", i1)):
            faults += [
                (f"fmi2Get{t}(vr=NULL, nvr=1)", state, lambda c, t=t, buf=buf: c.call(f"fmi2Get{t}", None, 1, buf)),
                (f"fmi2Get{t}(value=NULL)", state, lambda c, t=t: c.call(f"fmi2Get{t}", vrs(0), 1, None)),
                (f"fmi2Set{t}(vr=NULL, nvr=1)", state, lambda c, t=t, buf=buf: c.call(f"fmi2Set{t}", None, 1, buf)),
            ]
        for bad in (max_vr + 1, 999, 5000, 2**31, 2**32 - 1):
            faults.append((f"fmi2GetReal(vr={bad})", state, lambda c, bad=bad: c.call("fmi2GetReal", vrs(bad), 1, d1)))
            faults.append((f"fmi2SetReal(vr={bad})", state, lambda c, bad=bad: c.call("fmi2SetReal", vrs(bad), 1, d1)))
        if real_out:
            faults.append(
                (
                    "fmi2SetReal on an output",
                    state,
                    lambda c: c.call("fmi2SetReal", vrs(real_out.vr), 1, (ctypes.c_double * 1)(1.0)),
                )
            )
        if integer:
            faults.append(("fmi2GetReal on an Integer", state, lambda c: c.call("fmi2GetReal", vrs(integer.vr), 1, d1)))
        if real_out:
            faults.append(
                ("fmi2GetInteger on a Real", state, lambda c: c.call("fmi2GetInteger", vrs(real_out.vr), 1, i1))
            )
        faults.append(("fmi2GetString(value=NULL)", state, lambda c: c.call("fmi2GetString", vrs(0), 1, None)))
        settable_real = settable(lib, "Real", state)
        if settable_real:
            for value in (math.nan, math.inf, -math.inf):
                faults.append(
                    (
                        f"fmi2SetReal({settable_real.name}={value})",
                        state,
                        lambda c, value=value, vr=settable_real.vr: c.call(
                            "fmi2SetReal", vrs(vr), 1, (ctypes.c_double * 1)(value)
                        ),
                    )
                )
    if real_param_fixed:
        faults.append(
            (
                f"fmi2SetReal of the fixed parameter {real_param_fixed.name} after initialization",
                "stepComplete",
                lambda c: c.call("fmi2SetReal", vrs(real_param_fixed.vr), 1, (ctypes.c_double * 1)(1.0)),
            )
        )
    for label, t, step in [
        ("h < 0", 0.0, -h),
        ("h = 0", 0.0, 0.0),
        ("h = NaN", 0.0, math.nan),
        ("h = inf", 0.0, math.inf),
        ("t = NaN", math.nan, h),
        ("t = -inf", -math.inf, h),
        ("t ahead of the FMU", 10 * h, h),
        ("t behind the FMU", -h, h),
    ]:
        faults.append(
            (f"fmi2DoStep({label})", "stepComplete", lambda c, t=t, step=step: c.call("fmi2DoStep", t, step, 1))
        )
    # at t = 1e15 s a step of h is below the clock's resolution: t + h == t, time would stand still
    faults.append(
        ("fmi2DoStep(h below the resolution of t)", "stepComplete@1e15", lambda c: c.call("fmi2DoStep", 1e15, h, 1))
    )
    for label, args in [
        ("startTime = NaN", (0, 0.0, math.nan, 0, 0.0)),
        ("stopTime < startTime", (0, 0.0, 1.0, 1, 0.5)),
        ("startTime = inf", (0, 0.0, math.inf, 0, 0.0)),
    ]:
        faults.append(
            (f"fmi2SetupExperiment({label})", "instantiated", lambda c, args=args: c.call("fmi2SetupExperiment", *args))
        )
    faults += [
        (
            "fmi2SetDebugLogging(categories=NULL, n=1)",
            "stepComplete",
            lambda c: c.call("fmi2SetDebugLogging", 1, 1, None),
        ),
        (
            "fmi2SetDebugLogging(unknown category)",
            "stepComplete",
            lambda c: c.call("fmi2SetDebugLogging", 1, 1, (ctypes.c_char_p * 1)(b"noSuchCategory")),
        ),
        ("fmi2GetFMUstate(NULL)", "stepComplete", lambda c: c.call("fmi2GetFMUstate", None)),
        ("fmi2SetFMUstate(NULL)", "stepComplete", lambda c: c.call("fmi2SetFMUstate", None)),
        ("fmi2FreeFMUstate(NULL)", "stepComplete", lambda c: c.call("fmi2FreeFMUstate", None)),
        (
            "fmi2SerializedFMUstateSize(size=NULL)",
            "stepComplete",
            lambda c: c.call("fmi2SerializedFMUstateSize", None, None),
        ),
        ("fmi2SerializeFMUstate(state=NULL)", "stepComplete", lambda c: c.call("fmi2SerializeFMUstate", None, None, 0)),
        (
            "fmi2DeSerializeFMUstate(bytes=NULL)",
            "stepComplete",
            lambda c: c.call("fmi2DeSerializeFMUstate", None, 100, ctypes.byref(ctypes.c_void_p())),
        ),
        (
            "fmi2DeSerializeFMUstate(state=NULL)",
            "stepComplete",
            lambda c: c.call("fmi2DeSerializeFMUstate", b"x" * 64, 64, None),
        ),
        ("fmi2GetStatus(value=NULL)", "stepComplete", lambda c: c.call("fmi2GetStatus", 0, None)),
        ("fmi2GetRealStatus(value=NULL)", "stepComplete", lambda c: c.call("fmi2GetRealStatus", 2, None)),
        ("fmi2GetBooleanStatus(value=NULL)", "stepComplete", lambda c: c.call("fmi2GetBooleanStatus", 3, None)),
    ]
    return faults


# An argument fault in a call that touches the instance's variables or clock puts it in the error
# state (FMI 2.0: after fmi2Error only reading, fmi2Reset and fmi2FreeInstance are left); a fault
# in a call that only answers or hands out data (logging, status, FMU-state functions) changes
# nothing and the instance stays where it was.
LEAVES_STATE = ("fmi2SetDebugLogging", "fmi2Get", "fmi2Set", "fmi2Free", "fmi2Serial", "fmi2DeSerial")


def after_fault(label: str, state: str) -> str:
    if label.startswith(("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate")):
        return state
    if label.startswith(("fmi2SetDebugLogging", "fmi2Serial", "fmi2DeSerial")) or "Status(" in label:
        return state
    return "error"


@pytest.mark.parametrize("model", FMUS)
def test_argument_faults_are_errors_with_a_message(model):
    lib = library(model)
    problems = []
    for label, state, call in argument_faults(lib):
        inst = lib.instantiate()
        try:
            state, _, start = state.partition("@")
            inst.drive_to(state, float(start or 0.0))
            lib.messages.clear()
            status = call(inst)
            after = inst.call_state()
            expected = after_fault(label, state)
            errors = [m for m in lib.messages if m.startswith("[Error]")]
            if status != ERROR or not errors or after != expected:
                problems.append(
                    f"{label} in {state}: status {status}, state {after} (expected fmi2Error, a message and "
                    f"state {expected}); said {lib.messages}"
                )
            assert_usable(inst)
        finally:
            inst.free()
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("model", FMUS)
def test_nvr_zero_and_legal_settings_succeed(model):
    """nvr = 0 is a legal call in every state where the function is (with NULL arrays too), and a
    tunable parameter or an input may be set after initialization."""
    lib = library(model)
    for state in ("instantiated", "initializationMode", "stepComplete"):
        inst = lib.instantiate()
        try:
            inst.drive_to(state)
            for t in ("Real", "Integer", "Boolean", "String"):
                assert inst.call(f"fmi2Get{t}", None, 0, None) == OK, (t, lib.messages)
                assert inst.call(f"fmi2Set{t}", None, 0, None) == OK, (t, lib.messages)
            assert inst.call_state() == state
            v = settable(lib, "Real", state)
            if v:
                assert inst.call("fmi2SetReal", vrs(v.vr), 1, (ctypes.c_double * 1)(float(v.start or 0))) <= WARNING
        finally:
            inst.free()


def test_no_call_returns_pending_discard_from_a_step_or_fatal():
    """The states the matrix cannot reach are unreachable: no step of any FMU of ours returns
    fmi2Pending (stepInProgress) or fmi2Discard (stepFailed), and no argument fault is fatal."""
    for model in FMUS:
        lib = library(model)
        seen = set()
        for _label, state, call in argument_faults(lib):
            inst = lib.instantiate()
            state, _, start = state.partition("@")
            inst.drive_to(state, float(start or 0.0))
            seen.add(call(inst))
            inst.free()
        inst = lib.instantiate()
        inst.drive_to("stepComplete")
        for _ in range(20):
            seen.add(inst.step())
        inst.free()
        assert not seen & {PENDING, FATAL}, (model, seen)
        assert DISCARD not in seen, (model, seen)
