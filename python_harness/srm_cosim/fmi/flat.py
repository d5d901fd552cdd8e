"""The scalar view of a model description, what the rest of the harness reads whatever the FMI
version: one variable per value the master can connect, record or set, typed as FMI 2.0 types
them (Real, Integer, Boolean, String, Enumeration).

FMI 2.0 descriptions are that already and pass unchanged. An FMI 3.0 description is copied with:
- Float64 and Float32 typed Real; Int8 .. UInt64 typed Integer; Boolean, String and Enumeration
  as they are (Binary and Clock keep their names: no connection, record or set takes them);
- every array variable replaced by its elements, named as the map writes them: `i[2]` for element
  2 of `i` (1-based, as FMI 3.0's structured names count), `A[1,2]` for a matrix, in row-major
  order. An element gets a value reference of its own after the FMU's largest one; `elements`
  maps every value reference of the view back to the FMU's variable, the element's index in it,
  the variable's size and its FMI 3.0 type (fmu3.py reads and writes through it).

An array's size is its shape as fmpy reads it: fixed dimensions, or the start value of the
structural parameter that sizes it (a map cannot resize an array)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import attrs
from fmpy.model_description import ModelDescription, ModelVariable

FLOATS = ("Float64", "Float32")
INTEGERS = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
FMI2_TYPE = {**{t: "Real" for t in FLOATS}, **{t: "Integer" for t in INTEGERS}}


@dataclass(frozen=True)
class Element:
    """Where a value of the scalar view lives in an FMI 3.0 FMU."""

    vr: int  # the FMU's value reference of the variable
    index: int  # the element's position in the variable (row-major), 0 for a scalar
    size: int  # the variable's number of elements, 1 for a scalar
    type: str  # its FMI 3.0 type: Float64, Int32, Boolean, ...
    name: str  # the variable's name in the FMU


@attrs.define(eq=False)
class FlatDescription(ModelDescription):
    """An FMI 3.0 model description as scalars (see the module's docstring)."""

    native: ModelDescription | None = attrs.field(default=None, repr=False)
    elements: dict[int, Element] = attrs.field(factory=dict, repr=False)


def _starts(var: ModelVariable, size: int) -> list[str | None]:
    """The start value of each element (an array's start lists them, separated by blanks)."""
    if var.start is None:
        return [None] * size
    parts = str(var.start).split() if size > 1 or var.type != "String" else [str(var.start)]
    if len(parts) == size:
        return [*parts]
    if len(parts) == 1:  # one value for every element
        return [parts[0]] * size
    return [None] * size


def _element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    ranges = [range(1, n + 1) for n in shape]
    return [f"{name}[{','.join(str(k) for k in index)}]" for index in itertools.product(*ranges)]


def scalar_view(md: ModelDescription) -> ModelDescription:
    """The description as scalars: an FMI 2.0 one as it is, an FMI 3.0 one flattened."""
    if not str(md.fmiVersion).startswith("3."):
        return md
    next_vr = 1 + max((v.valueReference for v in md.modelVariables), default=0)
    variables: list[ModelVariable] = []
    elements: dict[int, Element] = {}
    for var in md.modelVariables:
        kind = FMI2_TYPE.get(var.type, var.type)
        shape = tuple(var.shape or ()) if var.dimensions else ()
        if not shape:
            variables.append(attrs.evolve(var, type=kind))
            elements[var.valueReference] = Element(var.valueReference, 0, 1, var.type, var.name)
            continue
        size = 1
        for n in shape:
            size *= n
        for index, (name, start) in enumerate(zip(_element_names(var.name, shape), _starts(var, size))):
            variables.append(
                attrs.evolve(var, name=name, valueReference=next_vr, type=kind, start=start, dimensions=[], shape=None)
            )
            elements[next_vr] = Element(var.valueReference, index, size, var.type, var.name)
            next_vr += 1
    fields = {a.name: getattr(md, a.name) for a in attrs.fields(ModelDescription) if a.init}
    fields["modelVariables"] = variables
    return FlatDescription(**fields, native=md, elements=elements)
