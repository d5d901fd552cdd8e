"""The system structure: which FMU's outputs land in which columns of a recording row, and which
block of those columns feeds which inputs. Built once from the connection map and the model
descriptions, before any FMU is instantiated; plain data, no ctypes.

Layout of a row: per FMU in stepping order, first its outputs that feed other FMUs as they are,
grouped by consumer so that the inputs one FMU takes from one source are one contiguous block (one
fmi2SetReal reads them in place), then its outputs that feed inputs declared in another unit of
the same dimensions (grouped the same way), then its recorded outputs: all of these the FMU's
fmi2GetReal writes. After them come the converted copies of the second group, which the master
computes and those consumers read. Integer and Boolean outputs that are recorded go to a separate
Integer row with the same per-FMU grouping."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from fmpy.model_description import ModelDescription

from srm_cosim.cosim.connections import Connection, ConnectionMap, MapError
from srm_cosim.fmi.units import Linear


@dataclass(frozen=True)
class Feed:
    """The inputs of one FMU fed by one source FMU, from a contiguous block of a row."""

    source: int  # index of the source FMU in the stepping order
    column: int  # first column of the block
    input_vrs: tuple[int, ...]  # the consumer's input value references, in block order


@dataclass(frozen=True)
class Conversion:
    """An FMU's converted outputs: column + j = factor[j] * (source_column + j) + offset[j] of the
    same row, computed right after the FMU has written its outputs."""

    source_column: int  # first column of the outputs to convert, as the FMU writes them
    column: int  # first column of the converted values
    factor: tuple[float, ...]
    offset: tuple[float, ...]


@dataclass(frozen=True)
class Member:
    """One FMU of the system and its place in the rows."""

    name: str
    column: int  # first column of its Real outputs
    output_vrs: tuple[int, ...]  # the Real outputs it writes per step: connection sources, then recorded
    feeds: tuple[Feed, ...]
    recorded: tuple[tuple[str, int], ...]  # (output name, column) of the recorded Real outputs
    int_column: int
    int_vrs: tuple[int, ...]
    int_recorded: tuple[tuple[str, int], ...]
    conversion: Conversion | None = None  # its outputs that feed inputs in another unit


@dataclass(frozen=True)
class SystemStructure:
    members: tuple[Member, ...]  # in stepping order
    width: int  # Real columns of a row
    int_width: int  # Integer columns of a row

    def index(self, name: str) -> int:
        return next(k for k, m in enumerate(self.members) if m.name == name)


def recordable(md: ModelDescription) -> tuple[list[str], list[str]]:
    """An FMU's Real outputs and its Integer/Boolean outputs, in model-description order."""
    reals = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    ints = [v.name for v in md.modelVariables if v.causality == "output" and v.type in ("Integer", "Boolean")]
    return reals, ints


def recorded_outputs(
    descriptions: Mapping[str, ModelDescription], record: Mapping[str, Sequence[str]] | None
) -> dict[str, tuple[list[str], list[str]]]:
    """Per FMU, the (Real, Integer) outputs to record: `record`'s choice, default every output."""
    chosen = {}
    for name, md in descriptions.items():
        reals, ints = recordable(md)
        wanted = list((record or {}).get(name, reals + ints))
        missing = [w for w in wanted if w not in reals and w not in ints]
        if missing:
            raise MapError(f"record.{name}: {missing} are not Real, Integer or Boolean outputs of {name}")
        chosen[name] = ([w for w in wanted if w in reals], [w for w in wanted if w in ints])
    return chosen


@dataclass(frozen=True)
class _Wiring:
    """What the layout is computed from: the map's connections, the stepping order, the
    conversions and every FMU's value references by name."""

    cmap: ConnectionMap
    order: Sequence[str]
    conversions: Mapping[Connection, Linear]
    refs: Mapping[str, Mapping[str, int]]

    def block(self, source: str, consumer: str, converted: bool) -> list[Connection]:
        """The connections from source to consumer, those with a conversion or those without."""
        return [
            c
            for c in self.cmap.connections
            if c.source_fmu == source and c.target_fmu == consumer and (c in self.conversions) == converted
        ]


def _place(
    wiring: _Wiring,
    name: str,
    column: int,
    int_column: int,
    recorded: tuple[list[str], list[str]],
    slot_of: dict[tuple[str, str], int],
) -> tuple[Member, int]:
    """One FMU's columns from `column` on (its feeds are filled in later); records in slot_of
    which column each input it feeds reads. Returns the member and the columns it takes."""
    outputs: list[str] = []
    for consumer in wiring.order:
        for c in wiring.block(name, consumer, False):
            slot_of[(consumer, c.target)] = column + len(outputs)
            outputs.append(c.source)
    converted = [c for consumer in wiring.order for c in wiring.block(name, consumer, True)]
    source_column = column + len(outputs)
    outputs += [c.source for c in converted]
    reals, ints = recorded
    real_columns = tuple((n, column + len(outputs) + j) for j, n in enumerate(reals))
    outputs += reals
    conversion = None
    if converted:
        first = column + len(outputs)  # the converted copies follow what the FMU writes
        for j, c in enumerate(converted):
            slot_of[(c.target_fmu, c.target)] = first + j
        conversion = Conversion(
            source_column,
            first,
            tuple(wiring.conversions[c].factor for c in converted),
            tuple(wiring.conversions[c].offset for c in converted),
        )
    refs = wiring.refs[name]
    member = Member(
        name,
        column,
        tuple(refs[n] for n in outputs),
        (),
        real_columns,
        int_column,
        tuple(refs[n] for n in ints),
        tuple((n, int_column + j) for j, n in enumerate(ints)),
        conversion,
    )
    return member, len(outputs) + len(converted)


def _feeds(wiring: _Wiring, name: str, slot_of: Mapping[tuple[str, str], int]) -> tuple[Feed, ...]:
    """The blocks of a consumer's inputs, per source: those as they are, then the converted ones."""
    feeds = []
    for k, source in enumerate(wiring.order):
        for through_conversion in (False, True):
            inputs = wiring.block(source, name, through_conversion)
            if inputs:
                vrs = tuple(wiring.refs[name][c.target] for c in inputs)
                feeds.append(Feed(k, slot_of[(name, inputs[0].target)], vrs))
    return tuple(feeds)


def build_structure(
    cmap: ConnectionMap,
    descriptions: Mapping[str, ModelDescription],
    order: Sequence[str],
    recorded: Mapping[str, tuple[list[str], list[str]]],
    conversions: Mapping[Connection, Linear] | None = None,
) -> SystemStructure:
    """The row layout of a validated map (connections.validate has checked every name and found
    the conversions)."""
    refs = {name: {v.name: v.valueReference for v in md.modelVariables} for name, md in descriptions.items()}
    wiring = _Wiring(cmap, order, conversions or {}, refs)
    slot_of: dict[tuple[str, str], int] = {}  # (consumer FMU, input) -> the column it reads
    placed = []
    column = int_column = 0
    for name in order:
        member, width = _place(wiring, name, column, int_column, recorded[name], slot_of)
        placed.append(member)
        column += width
        int_column += len(member.int_vrs)
    members = tuple(replace(m, feeds=_feeds(wiring, m.name, slot_of)) for m in placed)
    return SystemStructure(members, column, int_column)
