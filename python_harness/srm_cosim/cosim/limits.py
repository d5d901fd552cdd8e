"""What the master allows a misbehaving FMU (docs/master.md, "Misbehaving FMUs"): a wall-clock
limit per FMU call, a memory limit, what to do with a NaN or Inf output, and how much an FMU may
log per run. The map's [coupling] table sets them (call_timeout, memory_limit, nonfinite,
log_lines, log_bytes), `srm-cosim run` options override them; finite.py checks the outputs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from srm_cosim.errors import UserError

NONFINITE = ("stop", "warn")
KEYS = ("call_timeout", "memory_limit", "nonfinite", "log_lines", "log_bytes")


@dataclass(frozen=True)
class Limits:
    """Parameters:
    call_timeout  seconds one FMU call may take (wall clock); None: no limit. Set, the run goes
                  into a child process (isolate.py), which is killed when a call overruns
    memory_limit  MB the child process may grow by (its address space above what it had when it
                  started, RLIMIT_AS); None: no limit. Set, the run goes into a child process too
    nonfinite     "stop": a NaN or Inf output ends the run (the rows before it are kept);
                  "warn": a note once per variable, the run goes on
    log_lines     messages kept per FMU and run; further ones are counted, not kept
    log_bytes     bytes of messages kept per FMU and run, likewise
    """

    call_timeout: float | None = None
    memory_limit: float | None = None
    nonfinite: str = "stop"
    log_lines: int = 10_000
    log_bytes: int = 4_000_000

    @property
    def needs_child(self) -> bool:
        """A limit only a child process can enforce (a thread cannot stop a C call in progress)."""
        return self.call_timeout is not None or self.memory_limit is not None


def _positive(value: Any, where: str, integer: bool = False) -> Any:
    kinds = (int,) if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds) or not (value > 0 and math.isfinite(value)):
        what = "a positive whole number" if integer else "a positive number"
        raise UserError(f"{where}: expected {what}, got {value!r}")
    return value


def limits_from(table: dict[str, Any], where: str = "coupling", base: Limits | None = None) -> Limits:
    """The limits a table names (the map's [coupling] keys, or the run options), over `base`."""
    base = base or Limits()
    given = {key: table[key] for key in KEYS if table.get(key) is not None}
    for key in ("call_timeout", "memory_limit"):
        if key in given:
            _positive(given[key], f"{where}.{key}")
            given[key] = float(given[key])
    for key in ("log_lines", "log_bytes"):
        if key in given:
            _positive(given[key], f"{where}.{key}", integer=True)
    if "nonfinite" in given and given["nonfinite"] not in NONFINITE:
        raise UserError(f"{where}.nonfinite: expected one of {', '.join(NONFINITE)}, got {given['nonfinite']!r}")
    return Limits(**{**base.__dict__, **given})
