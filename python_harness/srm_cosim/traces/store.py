"""Reference traces on disk: the cases a folder holds, a drive case's scenario file, a trace's header.
traces.update writes them (`srm-cosim reference --update`), traces.run runs one on given FMUs and
checks it against its reference (`srm-cosim verify`). Layout and format: docs/reference-traces.md.

    references/SRMPlant/<case>/SRMPlant_in.csv, SRMPlant_ref.csv, SRMPlant_ref.opt
    references/DPTCController/<case>/DPTCController_in.csv, ..._ref.csv, ..._ref.opt
    references/drive/<case>/scenario.toml, plant_ref.csv, plant_ref.opt, controller_ref.csv, controller_ref.opt
    <family>/<case>/scenario.toml, map.toml, <fmu>_ref.csv, <fmu>_ref.opt   (recorded from a map or an SSP)
"""

from __future__ import annotations

import json
import re
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from srm_cosim.drive.scenario import METHODS, Profile, Scenario
from srm_cosim.errors import UserError
from srm_cosim.traces.cases import (
    DriveCase,
    profile_text,
)
from srm_cosim.traces.compare import (
    matches,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

REFERENCES = Path(__file__).resolve().parent / "references"
WRITTEN_BY = "written by `srm-cosim reference --update` from the FMUs of the checkout; never edit by hand"
SCENARIO_FILE = "scenario.toml"
MAP_FILE = "map.toml"  # a recorded case's connection map (srm-cosim reference --record)
RECORDED_KIND = re.compile(r'^kind = "recorded"', re.MULTILINE)  # the line of a recorded case's scenario.toml


class ReferenceCaseError(UserError):
    """A reference folder or an FMU that verify cannot use (exit code 2)."""


# ---------------------------------------------------------------------------------- cases on disk
@dataclass
class Case:
    """A case folder: a single-FMU case (<Model>_in.csv, _ref.csv, _ref.opt) or a closed loop
    (scenario.toml and <role>_ref.csv/.opt per FMU)."""

    root: Path
    folder: Path

    @property
    def name(self) -> str:
        return self.folder.relative_to(self.root).as_posix()

    @property
    def is_recorded(self) -> bool:
        """A case recorded from any map or SSP (traces.recorded): its scenario.toml says so."""
        scenario = self.folder / SCENARIO_FILE
        return scenario.is_file() and RECORDED_KIND.search(scenario.read_text()) is not None

    @property
    def is_drive(self) -> bool:
        """One of our closed-loop cases: plant and controller in the default wiring."""
        return (self.folder / SCENARIO_FILE).is_file() and not self.is_recorded

    def references(self) -> dict[str, Path]:
        """Per FMU label (the model of a single case, the role in a closed loop), its _ref.csv."""
        return {p.name[: -len("_ref.csv")]: p for p in sorted(self.folder.glob("*_ref.csv"))}

    @property
    def model(self) -> str:
        """The single-FMU case's model (the stem of its _in.csv)."""
        found = sorted(self.folder.glob("*_in.csv"))
        if len(found) != 1:
            raise ReferenceCaseError(f"{self.folder}: expected one <Model>_in.csv, found {len(found)}")
        return found[0].name[: -len("_in.csv")]


def find_cases(root: Path = REFERENCES, pattern: str | None = None) -> list[Case]:
    """Every case folder under root (a folder that holds a *_ref.csv), sorted by name."""
    if not root.is_dir():
        raise ReferenceCaseError(f"reference folder '{root}' does not exist")
    folders = sorted({p.parent for p in root.rglob("*_ref.csv")})
    cases = [Case(root, f) for f in folders]
    if pattern:
        cases = [c for c in cases if matches(pattern, c.name) or matches(pattern, c.folder.name)]
    if not cases:
        raise ReferenceCaseError(
            f"reference folder '{root}' holds no case" + (f" matching '{pattern}'" if pattern else "")
        )
    return cases


def read_scenario(path: Path) -> DriveCase:
    """A closed-loop case's scenario.toml as the DriveCase that wrote it."""
    try:
        data = tomllib.loads(path.read_text())
        record = data.get("record", {})
        scenario = Scenario(
            method=METHODS[data["method"]],
            speed=Profile.parse(data["speed"], f"{path}: speed"),
            load=Profile.parse(data["load"], f"{path}: load"),
            stop_time=float(data["stop_time"]),
            step_size=float(data["step_size"]),
            speed_mode=data["speed_mode"],
            control_mode=data["control_mode"],
            pwm=data["pwm"],
            start_at_operating_point=bool(data["start_at_operating_point"]),
        )
        return DriveCase(
            path.parent.name,
            scenario,
            coupling=data["coupling"],
            decimation=int(data["decimation"]),
            plant_outputs=tuple(record.get("plant", ())),
            controller_outputs=tuple(record.get("controller", ())),
        )
    except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ReferenceCaseError(f"{path}: not a scenario this version can run ({type(exc).__name__}: {exc})") from None


def toml_value(v: Any) -> str:
    """A value as TOML writes it: booleans, round-trip floats, JSON-quoted strings, lists."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return str(v)


def scenario_lines(s: Scenario, coupling: str, decimation: int) -> list[str]:
    """The scenario's keys of a scenario.toml, as `read_scenario` reads them."""
    key = next(k for k, v in METHODS.items() if v == s.method)
    return [
        f"method = {toml_value(key)}",
        f"speed = {toml_value(profile_text(s.speed))}  # rpm: a number, or <time>:<value> steps",
        f"load = {toml_value(profile_text(s.load))}  # N.m",
        f"stop_time = {toml_value(s.stop_time)}",
        f"step_size = {toml_value(s.step_size)}",
        f"coupling = {toml_value(coupling)}",
        f"pwm = {toml_value(s.pwm)}",
        f"speed_mode = {toml_value(s.speed_mode)}",
        f"control_mode = {toml_value(s.control_mode)}",
        f"start_at_operating_point = {toml_value(s.start_at_operating_point)}",
        f"decimation = {decimation}",
    ]


def run_options(s: Scenario, coupling: str, decimation: int) -> str:
    """The `srm-cosim run` options of a scenario (after `srm-cosim run`)."""
    key = next(k for k, v in METHODS.items() if v == s.method)
    return (
        f"--method {key} --speed {profile_text(s.speed)} --load {profile_text(s.load)} "
        f"--stop-time {s.stop_time!r} --coupling {coupling} --pwm {s.pwm} --speed-mode {s.speed_mode}"
        + (f" --decimation {decimation}" if decimation > 1 else "")
    )


def scenario_text(case: DriveCase) -> str:
    """scenario.toml: what `read_scenario` reads back, and what `srm-cosim run` options it means."""
    lines = [
        f"# {WRITTEN_BY}",
        f"# {case.describe()}",
        f"# the same run: srm-cosim run {run_options(case.scenario, case.coupling, case.decimation)}",
        *scenario_lines(case.scenario, case.coupling, case.decimation),
        "",
        "[record]  # the outputs recorded per FMU (every output when a list is missing)",
    ]
    for role, outputs in case.record().items():
        lines.append(f"{role} = [{', '.join(toml_value(o) for o in outputs)}]")
    return "\n".join(lines) + "\n"


def read_header(path: Path) -> list[str]:
    """The signal names of a trace (its header without "time")."""
    if not path.is_file():
        raise ReferenceCaseError(f"'{path}' does not exist")
    first = path.read_text().split("\n", 1)[0]
    names = [n.strip().strip('"') for n in first.split(",")]
    if not names or names[0] != "time":
        raise ReferenceCaseError(f"{path}:1: the first column must be 'time'")
    return names[1:]


def copy_case(case: Case, out: Path) -> Case:
    """A copy of a case folder under out/ (the same relative name), to change in a test."""
    target = out / case.name
    shutil.copytree(case.folder, target)
    return Case(out, target)
