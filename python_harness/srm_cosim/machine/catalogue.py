"""The machines a run can use by name, and the resolver from a `--machine` value to data files.

    analytic   the FMUs' shipped default (the analytic model of machine-model.md): nothing is set
    fea        the finite-element 12/8 machine of docs/machine-fea.md: fea_12_8.txt (fine grid)
               for the plant, fea_12_8_coarse.txt for the controller, and the phase resistance of
               its winding (fea_12_8.toml) for both
    FILE       any srm-machine-data file (docs/machine-data-format.md), given to both FMUs

`resolve(name)` gives a Machine; `Machine.overrides()` the FMU parameters that select it, in the
form of `--set` (FMU name -> {variable: value}) for the default map's `plant` and `controller`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from srm_cosim.errors import UserError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

HERE = Path(__file__).resolve().parent / "fea"

#: the named machines that ship with the package: name -> (plant file, controller file, geometry TOML)
NAMED: dict[str, tuple[str, str, str] | None] = {
    "analytic": None,
    "fea": ("fea_12_8.txt", "fea_12_8_coarse.txt", "fea_12_8.toml"),
}


class MachineError(UserError):
    """A --machine value that names no known machine and no readable file."""


@dataclass(frozen=True)
class Machine:
    """A machine for both FMUs; None data = the FMU's shipped default."""

    label: str
    plant_data: Path | None = None
    controller_data: Path | None = None
    parameters: dict[str, float] = field(default_factory=dict)  # set on both FMUs (e.g. R)

    def overrides(self, plant: str = "plant", controller: str = "controller") -> dict[str, dict[str, Any]]:
        """FMU parameters that select this machine (empty for the shipped default)."""
        out: dict[str, dict[str, Any]] = {}
        for fmu, data in ((plant, self.plant_data), (controller, self.controller_data)):
            values: dict[str, Any] = dict(self.parameters)
            if data is not None:
                values["machine_data"] = str(data)
            if values:
                out[fmu] = values
        return out


def phase_resistance(toml_path: Path) -> float:
    """[winding] phase_resistance_ohm of a geometry TOML."""
    raw = tomllib.loads(toml_path.read_text(encoding="utf-8"))
    value = raw.get("winding", {}).get("phase_resistance_ohm")
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not value >= 0:
        raise MachineError(f"{toml_path}: [winding] phase_resistance_ohm >= 0 expected")
    return float(value)


def resolve(name: str | Path) -> Machine:
    """The machine that `name` stands for: "analytic", "fea" or the path of a machine-data file.

    Raises:
        MachineError: one line naming the value and what is expected
    """
    text = str(name)
    if text in NAMED:
        files = NAMED[text]
        if files is None:
            return Machine(label=text)
        plant, controller, geometry = (HERE / f for f in files)
        for path in (plant, controller, geometry):
            if not path.is_file():
                raise MachineError(f"--machine {text}: {path} is missing from the package")
        return Machine(text, plant, controller, {"R": phase_resistance(geometry)})
    path = Path(text).expanduser()
    if not path.is_file():
        raise MachineError(
            f"--machine {text}: expected {' or '.join(NAMED)} or the path of a machine-data file "
            "(docs/machine-data-format.md); no such file"
        )
    path = path.resolve()
    return Machine(label=path.stem, plant_data=path, controller_data=path)
