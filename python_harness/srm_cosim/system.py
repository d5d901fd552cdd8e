"""The system structure: which FMU's outputs land in which columns of a recording row, and which
block of those columns feeds which inputs. Built once from the connection map and the model
descriptions, before any FMU is instantiated; plain data, no ctypes.

Layout of a row: per FMU in stepping order, first its outputs that feed other FMUs, grouped by
consumer so that the inputs one FMU takes from one source are one contiguous block (one
fmi2SetReal reads them in place), then its recorded outputs. Integer and Boolean outputs that
are recorded go to a separate Integer row with the same per-FMU grouping."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from fmpy.model_description import ModelDescription

from .connections import ConnectionMap, MapError


@dataclass(frozen=True)
class Feed:
    """The inputs of one FMU fed by one source FMU, from a contiguous block of a row."""

    source: int  # index of the source FMU in the stepping order
    column: int  # first column of the block
    input_vrs: tuple[int, ...]  # the consumer's input value references, in block order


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


def build_structure(
    cmap: ConnectionMap,
    descriptions: Mapping[str, ModelDescription],
    order: Sequence[str],
    recorded: Mapping[str, tuple[list[str], list[str]]],
) -> SystemStructure:
    """The row layout of a validated map (connections.validate has checked every name)."""
    refs = {name: {v.name: v.valueReference for v in md.modelVariables} for name, md in descriptions.items()}
    slot_of: dict[tuple[str, str], int] = {}  # (consumer FMU, input) -> column of its source
    placed = []
    column = int_column = 0
    for name in order:
        outputs: list[str] = []
        for consumer in order:
            for c in cmap.connections:
                if c.source_fmu == name and c.target_fmu == consumer:
                    slot_of[(consumer, c.target)] = column + len(outputs)
                    outputs.append(c.source)
        reals, ints = recorded[name]
        real_columns = tuple((n, column + len(outputs) + j) for j, n in enumerate(reals))
        outputs += reals
        placed.append(
            (
                name,
                column,
                tuple(refs[name][n] for n in outputs),
                real_columns,
                int_column,
                tuple(refs[name][n] for n in ints),
                tuple((n, int_column + j) for j, n in enumerate(ints)),
            )
        )
        column += len(outputs)
        int_column += len(ints)
    members = []
    for name, first, output_vrs, real_columns, first_int, int_vrs, int_columns in placed:
        feeds = []
        for k, source in enumerate(order):
            block = [c for c in cmap.connections if c.source_fmu == source and c.target_fmu == name]
            if block:
                feeds.append(Feed(k, slot_of[(name, block[0].target)], tuple(refs[name][c.target] for c in block)))
        members.append(Member(name, first, output_vrs, tuple(feeds), real_columns, first_int, int_vrs, int_columns))
    return SystemStructure(tuple(members), column, int_column)
