"""How the master integrates a Model Exchange member: the map's `solver` (me.py runs it).

[fmus.plant]
solver = "cvode"                                      # the defaults below
solver = { name = "cvode", rtol = 1e-8, max_step = 1e-5 }
solver = { name = "euler", step = 1e-6 }              # the step divides the communication step
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from srm_cosim.errors import UserError

SOLVERS = ("cvode", "euler")


@dataclass(frozen=True)
class Solver:
    """How the master integrates a Model Exchange member (the map's `solver`)."""

    name: str = "cvode"
    rtol: float = 1e-6  # cvode: relative tolerance
    max_step: float = math.inf  # cvode: the longest internal step [s]
    step: float | None = None  # euler: the fixed step [s]
    given: bool = True  # named in the map (else the default)

    def describe(self) -> str:
        if self.name == "euler":
            text = f"forward Euler (fmpy), step {self.step:g} s"
        else:
            limit = f", max step {self.max_step:g} s" if math.isfinite(self.max_step) else ""
            text = f"CVODE (SUNDIALS via fmpy: BDF, rtol {self.rtol:g}{limit}, restarted where its inputs change)"
        return text if self.given else text + " (the default: the map names no solver)"


def parse_solver(entry: Any, label: str) -> Solver:
    """The map's `solver` entry (a name, or a table of name and settings); a fault is a UserError
    naming `label` and what is expected."""
    table = {"name": entry} if isinstance(entry, str) else entry
    if not isinstance(table, dict) or table.get("name") not in SOLVERS:
        raise UserError(
            f"{label}: expected one of {', '.join(repr(s) for s in SOLVERS)} or a table "
            f'{{ name = "cvode", rtol = 1e-6, max_step = ... }} / {{ name = "euler", step = ... }}, got {entry!r}'
        )
    name = table["name"]
    allowed = {"cvode": {"name", "rtol", "max_step"}, "euler": {"name", "step"}}[name]
    extra = set(table) - allowed
    if extra:
        raise UserError(f"{label}: unknown key(s) {sorted(extra)} for {name}; expected {sorted(allowed - {'name'})}")
    numbers = {}
    for key in allowed - {"name"}:
        value = table.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < math.inf):
            raise UserError(f"{label}.{key}: expected a positive number, got {value!r}")
        numbers[key] = float(value)
    if name == "euler" and "step" not in numbers:
        raise UserError(f'{label}: euler needs its fixed step, e.g. {{ name = "euler", step = 1e-6 }}')
    if numbers.get("rtol", 0.0) >= 1.0:
        raise UserError(f"{label}.rtol: expected a relative tolerance below 1, got {numbers['rtol']}")
    default = Solver()
    return Solver(
        name, numbers.get("rtol", default.rtol), numbers.get("max_step", default.max_step), numbers.get("step")
    )


def check_step(solver: Solver, h: float, label: str) -> None:
    """An Euler step divides the communication step h."""
    if solver.step is not None:
        n = round(h / solver.step)
        if n < 1 or abs(n * solver.step - h) > 1e-9 * h:
            raise UserError(f"{label}.step: {solver.step:g} s does not divide the communication step {h:g} s")
