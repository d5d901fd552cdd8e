"""The units of a connection, from the FMUs' own UnitDefinitions (FMI 2.0, section 2.2.2): whether
the value passes as it is, needs a conversion (same dimensions, another factor or offset), cannot
be checked, or joins different dimensions. connections.validate asks; the master converts."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from fmpy.model_description import ModelDescription, ScalarVariable, Unit

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
DIMENSIONLESS = (0,) * len(BASE_UNITS)


@dataclass(frozen=True)
class Linear:
    """y = factor * x + offset: a value in one unit to the same quantity in another."""

    factor: float
    offset: float


@dataclass(frozen=True)
class DeclaredUnit:
    """The unit one variable declares, with its FMU's definition of it."""

    fmu: str
    name: str | None  # None: the variable declares no unit
    exponents: tuple[int, ...] | None  # of BASE_UNITS; None: no definition (a name only, or no unit)
    factor: float = 1.0  # value in base units = factor * value + offset
    offset: float = 0.0
    relative: bool = False  # relativeQuantity: a difference (of temperatures, say), converted without the offsets

    @property
    def dimensionless(self) -> bool:
        return self.exponents == DIMENSIONLESS

    def describe(self) -> str:
        """'Wb' [kg.m2.s-2.A-1], '1' [1], 'ppm' (not defined by plant), or no unit."""
        if self.name is None:
            return "no unit"
        if self.exponents is None:
            return f"'{self.name}' (not defined by {self.fmu})"
        return f"'{self.name}' [{dimension(self.exponents)}]"


def dimension(exponents: tuple[int, ...]) -> str:
    """The base-unit exponents as a product: kg.m2.s-2.A-1, or 1 when there are none."""
    parts = [name + (str(e) if e != 1 else "") for name, e in zip(BASE_UNITS, exponents) if e != 0]
    return ".".join(parts) or "1"


def unit_table(md: ModelDescription) -> dict[str, Unit]:
    """An FMU's unit definitions by name."""
    return {u.name: u for u in md.unitDefinitions if u.name is not None}


def declared_unit(fmu: str, units: Mapping[str, Unit], var: ScalarVariable) -> DeclaredUnit:
    """A variable's unit (its own, else its declared type's) as its FMU defines it. A unit without
    a BaseUnit is a name only, except '1', which FMI 2.0 reserves for dimensionless."""
    declared = var.declaredType
    name = var.unit or (declared.unit if declared is not None else None)
    relative = bool(declared is not None and getattr(declared, "relativeQuantity", False))
    own = getattr(var, "relativeQuantity", None)  # None: not given (or not read, as by fmpy 0.3.32)
    if own is not None:  # the variable's own attribute wins over its type's
        relative = bool(own)
    defined = units.get(name) if name is not None else None
    base = defined.baseUnit if defined is not None else None
    if base is not None:
        exponents = tuple(int(getattr(base, b)) for b in BASE_UNITS)
        return DeclaredUnit(fmu, name, exponents, float(base.factor), float(base.offset), relative)
    return DeclaredUnit(fmu, name, DIMENSIONLESS if name == "1" else None, relative=relative)


@dataclass(frozen=True)
class Verdict:
    """How a connection's units relate. At most one of the three is set; none: it passes silently."""

    conversion: Linear | None = None  # the master converts the value
    note: str | None = None  # it passes as it is, and the run's notes say why
    mismatch: str | None = None  # it cannot be right or cannot be checked: refused unless allowed


def linear(source: DeclaredUnit, target: DeclaredUnit) -> Linear | None:
    """The conversion between two definitions of the same dimensions, None when it is the identity:
    y = ((f_s x + o_s) - o_t) / f_t, with the offsets dropped for a relative quantity."""
    relative = source.relative or target.relative
    o_s, o_t = (0.0, 0.0) if relative else (source.offset, target.offset)
    factor = source.factor / target.factor
    offset = (o_s - o_t) / target.factor
    return None if factor == 1.0 and offset == 0.0 else Linear(factor, offset)


def judge(source: DeclaredUnit, target: DeclaredUnit) -> Verdict:
    """The rules of docs/master.md, Units."""
    if source.name is None or target.name is None:
        # a side without a unit promises nothing: nothing to check, worth a note only when the
        # other side says it is a physical quantity
        declared = target if source.name is None else source
        if declared.name is None or declared.dimensionless:
            return Verdict()
        side = "output" if source.name is None else "input"
        note = f"{source.describe()} to {target.describe()}, passed as it is (the {side} declares no unit)"
        return Verdict(note=note)
    if source.exponents is None or target.exponents is None:
        if source.name == target.name:
            return Verdict()
        return Verdict(
            mismatch=f"units {source.describe()} and {target.describe()} cannot be checked: "
            "a unit without a BaseUnit definition is a name only, and the names differ"
        )
    if source.exponents != target.exponents:
        return Verdict(mismatch=f"unit mismatch, {source.describe()} to {target.describe()}: different dimensions")
    if (source.factor, source.offset) == (target.factor, target.offset):
        return Verdict()  # the same unit, perhaps by another name (N.m and J)
    for unit in (source, target):
        if not (math.isfinite(unit.factor) and unit.factor != 0.0 and math.isfinite(unit.offset)):
            return Verdict(
                mismatch=f"unit {unit.describe()} of {unit.fmu} has factor {unit.factor:g} and offset "
                f"{unit.offset:g}: no conversion from or to it"
            )
    return Verdict(conversion=linear(source, target))
