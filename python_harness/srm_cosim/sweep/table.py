"""A sweep's table on disk: stem.csv always (floats with repr, so it reads back to the bits),
stem.parquet too when pyarrow (the `parquet` extra) can be imported."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # every bit: the table reads back as the run computed it
    return value


def _columns(table: Sequence[dict[str, Any]]) -> list[str]:
    """Every row's names, in the order they first appear."""
    names: list[str] = []
    for row in table:
        names += [k for k in row if k not in names]
    return names


def write_table(table: Sequence[dict[str, Any]], stem: Path) -> list[Path]:
    """stem.csv always; stem.parquet too when pyarrow can be imported. Returns the files written."""
    names = _columns(table)
    csv_path = stem.with_suffix(".csv")
    with csv_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=names, lineterminator="\n")
        writer.writeheader()
        for row in table:
            writer.writerow({k: _cell(row.get(k)) for k in names})
    parquet = write_parquet(table, names, stem.with_suffix(".parquet"))
    return [csv_path] if parquet is None else [csv_path, parquet]


def write_parquet(table: Sequence[dict[str, Any]], names: Sequence[str], path: Path) -> Path | None:
    """The table as Parquet, each column of one type; None (nothing written) without pyarrow."""
    try:  # pyarrow: the optional `parquet` extra, and heavy (a fraction of a second): only when writing
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    columns = {}
    for name in names:
        column = [row.get(name) for row in table]
        kinds = {type(v) for v in column if v is not None}
        if kinds <= {int, float} and kinds != {int, float}:
            columns[name] = column
        elif kinds <= {int, float}:
            columns[name] = [None if v is None else float(v) for v in column]
        elif kinds == {bool}:
            columns[name] = column
        else:
            columns[name] = [None if v is None else str(v) for v in column]
    pq.write_table(pa.table(columns), path)
    return path
