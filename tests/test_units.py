"""Units of connections against known answers: the rules of connections.validate on small model
descriptions (conversion, silent pass, note, refusal), and the master's conversions in a run,
rad -> deg from the plant's theta and K -> degC with an offset, in both coupling modes."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from srm_cosim.cosim.connections import Connection, ConnectionMap, MapError, load_map, map_from_dict, validate
from srm_cosim.cosim.master import InputSignal, Master
from srm_cosim.cosim.system import Conversion, Feed
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario, default_map
from srm_cosim.fmi.units import DeclaredUnit, Linear, linear

# One library of unit definitions for the small model descriptions below; ppm and ppb are names
# only (no BaseUnit). (A unit not listed at all is refused by fmpy when it reads the FMU.)
UNITS = {
    "1": "<Unit name='1'/>",
    "%": "<Unit name='%'><BaseUnit factor='0.01'/></Unit>",
    "rad": "<Unit name='rad'><BaseUnit rad='1'/></Unit>",
    "deg": "<Unit name='deg'><BaseUnit rad='1' factor='0.017453292519943295'/></Unit>",
    "rad/s": "<Unit name='rad/s'><BaseUnit s='-1' rad='1'/></Unit>",
    "rpm": "<Unit name='rpm'><BaseUnit s='-1' rad='1' factor='0.10471975511965977'/></Unit>",
    "K": "<Unit name='K'><BaseUnit K='1'/></Unit>",
    "degC": "<Unit name='degC'><BaseUnit K='1' offset='273.15'/></Unit>",
    "degF": "<Unit name='degF'><BaseUnit K='1' factor='0.5555555555555556' offset='255.37222222222223'/></Unit>",
    "A": "<Unit name='A'><BaseUnit A='1'/></Unit>",
    "Wb": "<Unit name='Wb'><BaseUnit kg='1' m='2' s='-2' A='-1'/></Unit>",
    "N.m": "<Unit name='N.m'><BaseUnit kg='1' m='2' s='-2'/></Unit>",
    "J": "<Unit name='J'><BaseUnit kg='1' m='2' s='-2'/></Unit>",
    "ppm": "<Unit name='ppm'/>",
    "ppb": "<Unit name='ppb'/>",
    "broken": "<Unit name='broken'><BaseUnit K='1' factor='0'/></Unit>",
}
# (factor, offset) of the base unit, for the formula y = ((f_s x + o_s) - o_t) / f_t
BASE = {"rad": (1.0, 0.0), "deg": (0.017453292519943295, 0.0), "rad/s": (1.0, 0.0), "rpm": (0.10471975511965977, 0.0)}
BASE |= {"K": (1.0, 0.0), "degC": (1.0, 273.15), "degF": (0.5555555555555556, 255.37222222222223)}
BASE |= {"1": (1.0, 0.0), "%": (0.01, 0.0)}


def real(name: str, causality: str, vr: int, unit: str | None, declared: str | None, relative: bool) -> str:
    attributes = (f" unit='{unit}'" if unit else "") + (" relativeQuantity='true'" if relative else "")
    start = " start='0'" if causality == "input" else ""
    declared_type = f" declaredType='{declared}'" if declared else ""
    return (
        f"<ScalarVariable name='{name}' valueReference='{vr}' causality='{causality}' variability='continuous'>"
        f"<Real{declared_type}{attributes}{start}/></ScalarVariable>"
    )


def description(
    tmp_path: Path,
    name: str,
    output: str | None,
    input: str | None,
    *,
    declared: str | None = None,
    relative: bool = False,
) -> ModelDescription:
    """A model description with one output y and one input u in the given units (each FMU
    defines the units of UNITS it uses). declared: y's unit comes from a declared type
    instead of its own attribute; relative: y is a relativeQuantity (said by its declared type:
    fmpy 0.3 does not read a variable's own relativeQuantity attribute)."""
    used = sorted({u for u in (output, input) if u in UNITS})
    units = f"<UnitDefinitions>{''.join(UNITS[u] for u in used)}</UnitDefinitions>" if used else ""
    types = ""
    if declared:
        quantity = " relativeQuantity='true'" if relative else ""
        types = f"<TypeDefinitions><SimpleType name='{declared}'><Real unit='{output}'{quantity}/></SimpleType>"
        types += "</TypeDefinitions>"
    y_unit = None if declared else output
    text = (
        "<?xml version='1.0' encoding='UTF-8'?>"
        f"<fmiModelDescription fmiVersion='2.0' modelName='{name}' guid='{{{name}}}' "
        "variableNamingConvention='structured' numberOfEventIndicators='0'>"
        f"<CoSimulation modelIdentifier='{name}'/>{units}{types}<ModelVariables>"
        + real("u", "input", 0, input, None, False)
        + real("y", "output", 1, y_unit, declared, relative and not declared)
        + "</ModelVariables><ModelStructure><Outputs><Unknown index='2'/></Outputs></ModelStructure>"
        "</fmiModelDescription>"
    )
    path = tmp_path / f"{name}.xml"
    path.write_text(text)
    return read_model_description(str(path))


def check(tmp_path: Path, source: str | None, target: str | None, **options):
    """validate() of a.y [source] -> b.u [target]."""
    cmap = map_from_dict(
        {
            "fmus": {"a": {"path": "a.fmu", "inputs": {"u": 0.0}}, "b": {"path": "b.fmu"}},
            "connections": {"a.y": "b.u"},
        }
    )
    allow = options.pop("allow_unit_mismatch", False)
    descriptions = {
        "a": description(tmp_path, "a", source, None, **options),
        "b": description(tmp_path, "b", None, target),
    }
    return validate(cmap, descriptions, allow_unit_mismatch=allow), cmap.connections[0]


LABEL = '"a.y" = "b.u"'


@pytest.mark.parametrize(
    "source, target",
    [("rad", "deg"), ("deg", "rad"), ("rpm", "rad/s"), ("K", "degC"), ("degC", "K"), ("degF", "degC"), ("%", "1")],
)
def test_the_same_dimensions_in_other_units_are_converted_by_the_formula(tmp_path, source, target):
    """y = ((f_s x + o_s) - o_t) / f_t, silently."""
    checked, connection = check(tmp_path, source, target)
    assert checked.notes == []
    conversion = checked.conversions[connection]
    (f_s, o_s), (f_t, o_t) = BASE[source], BASE[target]
    x = np.array([-400.0, -1.0, 0.0, 0.5, 20.0, 273.15, 1e6])
    np.testing.assert_allclose(conversion.factor * x + conversion.offset, ((f_s * x + o_s) - o_t) / f_t, rtol=1e-15)


@pytest.mark.parametrize(
    "source, target, factor, offset",
    [("rad", "deg", 180 / math.pi, 0.0), ("K", "degC", 1.0, -273.15), ("degC", "K", 1.0, 273.15), ("%", "1", 0.01, 0)],
)
def test_the_conversions_are_the_known_factors_and_offsets(tmp_path, source, target, factor, offset):
    """The figures a reader knows, independently of the formula."""
    checked, connection = check(tmp_path, source, target)
    conversion = checked.conversions[connection]
    assert conversion.factor == pytest.approx(factor, rel=1e-15) and conversion.offset == offset


def test_a_relative_quantity_is_converted_without_the_offsets(tmp_path):
    """A temperature difference of 9 degF is 5 K, not 5 K + 255.37 K: relativeQuantity, from the
    declared type or (when a reader gives it) from the variable itself."""
    checked, connection = check(tmp_path, "degF", "K", declared="TemperatureDifference", relative=True)
    conversion = checked.conversions[connection]
    assert conversion.offset == 0.0 and conversion.factor * 9.0 == pytest.approx(5.0, rel=1e-15)
    degF = DeclaredUnit("a", "degF", (0, 0, 0, 0, 1, 0, 0, 0), 0.5555555555555556, 255.37222222222223, relative=True)
    kelvin = DeclaredUnit("b", "K", (0, 0, 0, 0, 1, 0, 0, 0))
    assert linear(degF, kelvin) == conversion and linear(replace(degF, relative=False), kelvin).offset != 0.0


def test_a_unit_from_a_declared_type_is_the_variables_unit(tmp_path):
    checked, connection = check(tmp_path, "deg", "rad", declared="Angle")
    assert checked.conversions[connection].factor == 0.017453292519943295


@pytest.mark.parametrize(
    "source, target",
    [
        ("rad", "rad"),  # the same unit: no conversion at all
        ("N.m", "J"),  # other names, the same definition
        ("1", None),  # dimensionless and no unit, either way round
        (None, "1"),
        (None, None),
        ("%", None),  # a unit without BaseUnit exponents is dimensionless too
        ("ppm", "ppm"),  # names only, but equal
    ],
)
def test_equal_and_dimensionless_units_pass_silently_unconverted(tmp_path, source, target):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        checked, _ = check(tmp_path, source, target)
    assert checked.notes == [] and checked.conversions == {}


@pytest.mark.parametrize(
    "source, target, note",
    [
        ("rad", None, "'rad' [rad] to no unit, passed as it is (the input declares no unit)"),
        (None, "A", "no unit to 'A' [A], passed as it is (the output declares no unit)"),
        ("ppm", None, "'ppm' (not defined by a) to no unit, passed as it is (the input declares no unit)"),
    ],
)
def test_a_unit_against_no_unit_passes_with_a_note(tmp_path, source, target, note):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        checked, _ = check(tmp_path, source, target)
    assert checked.notes == [f"connections: {LABEL}: {note}"] and checked.conversions == {}


MISMATCHES = [
    ("Wb", "A", "unit mismatch, 'Wb' [kg.m2.s-2.A-1] to 'A' [A]: different dimensions"),
    ("rad/s", "rad", "unit mismatch, 'rad/s' [s-1.rad] to 'rad' [rad]: different dimensions"),
    ("rad", "1", "unit mismatch, 'rad' [rad] to '1' [1]: different dimensions"),
    ("ppm", "ppb", "units 'ppm' (not defined by a) and 'ppb' (not defined by b) cannot be checked"),
    ("ppm", "1", "units 'ppm' (not defined by a) and '1' [1] cannot be checked"),
    ("K", "broken", "unit 'broken' [K] of b has factor 0 and offset 0: no conversion from or to it"),
]


@pytest.mark.parametrize("source, target, message", MISMATCHES)
def test_different_dimensions_and_unchecked_names_are_refused(tmp_path, source, target, message):
    with pytest.raises(MapError) as err:
        check(tmp_path, source, target)
    assert str(err.value).startswith(f"connections: {LABEL}: {message}")
    assert "allow_unit_mismatch" in str(err.value)


@pytest.mark.parametrize("source, target, message", MISMATCHES)
def test_allow_unit_mismatch_passes_them_unconverted_with_a_note(tmp_path, source, target, message):
    checked, _ = check(tmp_path, source, target, allow_unit_mismatch=True)
    assert checked.conversions == {}
    assert len(checked.notes) == 1 and checked.notes[0].startswith(f"connections: {LABEL}: {message}")
    assert checked.notes[0].endswith("passed as it is (allow_unit_mismatch)")


# ---------------------------------------------------------------------------------------------
# In a run: the master converts on the way, and refuses what cannot be right


def plant_into_probe(plant_fmu: Path, probe_fmu: Path, source: str = "theta", **coupling) -> dict:
    """The plant at a held 400 rpm, unpowered; its `source` feeds the probe's rotor_angle [deg]."""
    return {
        "fmus": {
            "plant": {
                "path": str(plant_fmu),
                "parameters": {"speed_mode": 1},
                "inputs": {"duty[1]": 0.0, "duty[2]": 0.0, "duty[3]": 0.0, "T_load": 0.0, "omega_set": 41.9},
            },
            "probe": {"path": str(probe_fmu), "inputs": {"temperature": 20.0}},
        },
        "connections": {f"plant.{source}": "probe.rotor_angle"},
        "coupling": coupling,
    }


@pytest.mark.parametrize("mode, delay", [("jacobi", 1), ("gauss-seidel", 0)])
def test_the_plants_angle_reaches_the_probe_in_degrees(plant_fmu, angle_probe_fmu, mode, delay):
    """theta [rad] -> rotor_angle [deg]: the probe reports theta * 180/pi to the last ulps, from
    the step before (Jacobi) or the same point (Gauss-Seidel, plant first)."""
    data = plant_into_probe(plant_fmu, angle_probe_fmu, mode=mode, order=["plant", "probe"])
    master = Master(map_from_dict(data), progress=False)
    result = master.run(0.05)
    theta, received = result["plant.theta"], result["probe.angle_received"]
    assert theta[-1] == pytest.approx(41.9 * 0.05, rel=1e-9)  # the angle the plant reports stays in rad
    np.testing.assert_array_max_ulp(received[delay:], theta[: len(theta) - delay] * 180 / math.pi, maxulp=4)
    assert master.notes == []


def two_probes(probe_fmu: Path, mode: str, steps: int, decimation: int = 1) -> Master:
    """'source' holds a temperature and an angle the scenario ramps, and reports them in K and
    deg; 'probe' takes the temperature in degC (converted, with an offset) and the angle in deg
    (as it is), both from the one source."""
    data = {
        "fmus": {"source": {"path": str(probe_fmu)}, "probe": {"path": str(probe_fmu)}},
        "connections": {
            "source.temperature_kelvin": "probe.temperature",
            "source.angle_received": "probe.rotor_angle",
        },
        "coupling": {"order": ["source", "probe"]},
    }
    k = np.arange(steps)
    inputs = [InputSignal("source", "temperature", 20.0 + 0.37 * k), InputSignal("source", "rotor_angle", 0.9 * k)]
    return Master(
        map_from_dict(data), coupling=mode, step_size=1e-3, inputs=inputs, decimation=decimation, progress=False
    )


def test_the_converted_copies_follow_the_columns_their_fmu_writes(angle_probe_fmu):
    """The row of two_probes: source writes the angle for the probe (0), the kelvin to convert (1)
    and its recorded outputs (2-4); the master writes the degC copy (5); the probe reads column 0
    as it is and column 5 converted, each block with one fmi2SetReal."""
    source, probe = two_probes(angle_probe_fmu, "jacobi", 10).structure.members
    assert source.output_vrs == (2, 4, 2, 3, 4) and source.conversion == Conversion(1, 5, (1.0,), (-273.15,))
    assert probe.column == 6 and probe.conversion is None
    assert probe.feeds == (Feed(0, 0, (0,)), Feed(0, 5, (1,)))


@pytest.mark.parametrize("mode, delay", [("jacobi", 1), ("gauss-seidel", 0)])
def test_an_offset_conversion_beside_an_unconverted_input_from_the_same_fmu(angle_probe_fmu, mode, delay):
    """K -> degC: y = ((1 x + 0) - 273.15) / 1, exactly, while the angle from the same source
    passes untouched."""
    steps = 300
    master = two_probes(angle_probe_fmu, mode, steps)
    assert master.notes == [] and list(master.conversions.values()) == [Linear(1.0, -273.15)]
    result = master.run(steps * 1e-3)
    kelvin, received = result["source.temperature_kelvin"], result["probe.temperature_received"]
    np.testing.assert_array_equal(kelvin[1:], (20.0 + 0.37 * np.arange(steps)) + 273.15)
    expected = ((1.0 * kelvin + 0.0) - 273.15) / 1.0
    np.testing.assert_array_equal(received[1 + delay :], expected[1 : len(expected) - delay])
    angle = result["source.angle_received"]
    np.testing.assert_array_equal(result["probe.angle_received"][delay:], angle[: len(angle) - delay])


@pytest.mark.parametrize("mode", ["jacobi", "gauss-seidel"])
def test_converted_values_survive_decimation(angle_probe_fmu, mode):
    """Points that are not kept go to scratch rows, which are converted like the others: every
    third point equals the full run's."""
    steps = 2 * 2000 + 11  # crosses the master's chunk boundaries
    full = two_probes(angle_probe_fmu, mode, steps).run(steps * 1e-3)
    thin = two_probes(angle_probe_fmu, mode, steps, decimation=3).run(steps * 1e-3)
    for fmu, signals in full.signals.items():
        for name, values in signals.items():
            np.testing.assert_array_equal(thin.signals[fmu][name], values[::3], err_msg=f"{fmu}.{name}")


def rewired(cmap: ConnectionMap, old: Connection, new: Connection) -> ConnectionMap:
    assert old in cmap.connections
    return replace(cmap, connections=[new if c == old else c for c in cmap.connections])


WRONG_WIRES = [
    (
        Connection("plant", "i_sense[1]", "controller", "i[1]"),
        Connection("plant", "psi[1]", "controller", "i[1]"),
        """connections: "plant.psi[1]" = "controller.i[1]": unit mismatch, 'Wb' [kg.m2.s-2.A-1] to 'A' [A]""",
    ),
    (
        Connection("plant", "theta", "controller", "theta"),
        Connection("plant", "omega", "controller", "theta"),
        """connections: "plant.omega" = "controller.theta": unit mismatch, 'rad/s' [s-1.rad] to 'rad' [rad]""",
    ),
]


@pytest.mark.parametrize("old, new, message", WRONG_WIRES)
def test_a_drive_wired_across_dimensions_is_refused_and_runs_only_when_allowed(
    plant_fmu, controller_fmu, old, new, message
):
    cmap = rewired(default_map(plant_fmu, controller_fmu), old, new)
    scenario = Scenario(stop_time=0.01)
    with pytest.raises(MapError) as err:
        run_drive(scenario, cmap=cmap, progress=False)
    assert str(err.value).startswith(message + ": different dimensions")
    run = run_drive(scenario, cmap=cmap, progress=False, allow_unit_mismatch=True)
    assert run.result.notes == [message + ": different dimensions; passed as it is (allow_unit_mismatch)"]
    assert len(run.result.time) == 101


def test_an_allowed_mismatch_passes_the_value_as_it_is(plant_fmu, angle_probe_fmu):
    """omega [rad/s] into rotor_angle [deg]: refused; allowed, the probe gets omega itself."""
    data = plant_into_probe(plant_fmu, angle_probe_fmu, source="omega")
    with pytest.raises(MapError, match=r"'rad/s' \[s-1.rad\] to 'deg' \[rad\]: different dimensions"):
        Master(map_from_dict(data), progress=False)
    result = Master(map_from_dict(data), progress=False, allow_unit_mismatch=True).run(0.01)
    np.testing.assert_array_equal(result["probe.angle_received"][1:], result["plant.omega"][:-1])


def test_the_default_drive_and_the_hysteresis_map_need_no_conversion_and_say_nothing(
    plant_fmu, controller_fmu, hysteresis_fmu, tmp_path
):
    from test_master import user_map  # tests/maps/hysteresis.toml pointed at the FMUs under test

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        master = Master(default_map(plant_fmu, controller_fmu), inputs=Scenario().inputs(), progress=False)
        assert master.notes == [] and master.conversions == {}
        assert all(m.conversion is None for m in master.structure.members)
        run = run_drive(Scenario(stop_time=0.01), plant=plant_fmu, controller=controller_fmu, progress=False)
        assert run.result.notes == []
        other = Master(load_map(user_map(tmp_path, plant_fmu, hysteresis_fmu)), progress=False)
        assert other.notes == [] and other.conversions == {}


def test_the_command_line_refuses_a_mismatch_and_runs_it_with_allow_unit_mismatch(plant_fmu, controller_fmu, tmp_path):
    """The map of the Wb -> A miswiring as a file: exit 2 with the message, or with
    --allow-unit-mismatch a run whose output carries the note."""
    old, new, message = WRONG_WIRES[0]
    cmap = rewired(default_map(plant_fmu, controller_fmu), old, new)
    connections: dict[str, list[str]] = {}
    for c in cmap.connections:
        connections.setdefault(f"{c.source_fmu}.{c.source}", []).append(f"{c.target_fmu}.{c.target}")
    path = tmp_path / "miswired.json"
    path.write_text(
        json.dumps({"fmus": {n: {"path": str(s.path)} for n, s in cmap.fmus.items()}, "connections": connections})
    )
    args = ["run", "--connections", str(path), "--stop-time", "0.01", "--output", str(tmp_path / "out"), "--quiet"]
    command = [sys.executable, "-m", "srm_cosim.cli", *args, "--no-plot"]
    refused = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert refused.returncode == 2 and message in refused.stderr and "warning" not in refused.stderr
    allowed = subprocess.run([*command, "--allow-unit-mismatch"], capture_output=True, text=True, timeout=600)
    assert allowed.returncode == 0, allowed.stderr
    assert f"note: {message}: different dimensions; passed as it is (allow_unit_mismatch)" in allowed.stdout
    assert allowed.stderr == ""
