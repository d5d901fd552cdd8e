"""Reference traces on disk: writes every case of reference_cases.py from the current FMUs
(`srm-cosim reference --update`), finds the cases a folder holds, runs one on given FMUs and
compares it with its reference (`srm-cosim verify`). Layout and format: docs/reference-traces.md.

    references/SRMPlant/<case>/SRMPlant_in.csv, SRMPlant_ref.csv, SRMPlant_ref.opt
    references/DPTCController/<case>/DPTCController_in.csv, ..._ref.csv, ..._ref.opt
    references/drive/<case>/scenario.toml, plant_ref.csv, plant_ref.opt, controller_ref.csv, controller_ref.opt
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.model_description import ModelDescription

from srm_cosim.cosim.connections import ConnectionMap, FmuSpec
from srm_cosim.cosim.master import InputSignal, Master, SimulationError, step_count
from srm_cosim.cosim.results import write_csv
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import METHODS, Profile, Scenario, default_map
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import FmuCallError, model_description
from srm_cosim.locations import fmu_path
from srm_cosim.machine.geometry import Geometry
from srm_cosim.traces.cases import (
    CONTROLLER_CASES,
    CONTROLLER_MODEL,
    DRIVE,
    DRIVE_CONTROLLER_TOLERANCES,
    DRIVE_PLANT_TOLERANCES,
    PLANT_CASES,
    PLANT_MODEL,
    STEP,
    ControllerCase,
    DriveCase,
    PlantCase,
    drive_cases,
    options_for,
    profile_text,
)
from srm_cosim.traces.compare import (
    CompareInputError,
    FileReport,
    Options,
    compare_traces,
    matches,
    read_options,
    read_trace,
)
from srm_cosim.traces.compare import write_options as _write_options

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

REFERENCES = Path(__file__).resolve().parent / "references"
WRITTEN_BY = "written by `srm-cosim reference --update` from the FMUs of the checkout; never edit by hand"
SCENARIO_FILE = "scenario.toml"
ROLES = {PLANT_MODEL: "plant", CONTROLLER_MODEL: "controller"}  # the master's FMU name per model


class ReferenceError(UserError):
    """A reference folder or an FMU that verify cannot use (exit code 2)."""


# ---------------------------------------------------------------------------------- running
def _unfed_inputs(md: ModelDescription, fed: Iterable[str]) -> dict[str, float]:
    """The Real inputs of an FMU that a case does not drive, at their start values (a user's FMU
    may have more inputs than ours)."""
    fed = set(fed)
    return {
        v.name: float(v.start or 0.0)
        for v in md.modelVariables
        if v.causality == "input" and v.type == "Real" and v.name not in fed
    }


def run_single(
    fmu: Path,
    options: Options,
    inputs: Mapping[str, np.ndarray],
    outputs: Sequence[str] | None = None,
    *,
    name: str = "fmu",
    overrides: Mapping[str, Any] | None = None,
) -> dict[str, np.ndarray]:
    """One FMU alone through the master: options' start values (and overrides) in initialization
    mode with the inputs' first row, then row k of `inputs` over [t_k, t_k+h]; returns time and
    the chosen outputs (default: every output) at t_0..t_N, as fmpy.simulate_fmu would.

    inputs: "time" and one array per input, a row per communication point t_0.. (at least N)."""
    t0, h = options.start_time, options.step_size
    n = step_count(t0, options.stop_time, h)
    t_in = np.asarray(inputs["time"], dtype=float)
    if len(t_in) < n or np.any(np.abs(t_in[:n] - (t0 + np.arange(n) * h)) > 1e-12 * max(1.0, abs(options.stop_time))):
        raise CompareInputError(
            f"inputs: expected a row at every communication point t0 + k*h ({t0:g} s + k*{h:g} s, {n} rows at least)"
        )
    md = model_description(fmu)
    signals = [
        InputSignal(name, var, np.asarray(values, dtype=float)[:n]) for var, values in inputs.items() if var != "time"
    ]
    spec = FmuSpec(name, Path(fmu), inputs=_unfed_inputs(md, inputs))
    cmap = ConnectionMap({name: spec}, [], coupling="jacobi", step_size=h, origin=f"single-FMU case of {fmu}")
    master = Master(
        cmap,
        step_size=h,
        inputs=signals,
        overrides={name: {**options.start_values, **(overrides or {})}},
        record={name: list(outputs)} if outputs is not None else None,
        progress=False,
    )
    return master.run(options.stop_time, options.start_time).of(name)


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
    def is_drive(self) -> bool:
        return (self.folder / SCENARIO_FILE).is_file()

    def references(self) -> dict[str, Path]:
        """Per FMU label (the model of a single case, the role in a closed loop), its _ref.csv."""
        return {p.name[: -len("_ref.csv")]: p for p in sorted(self.folder.glob("*_ref.csv"))}

    @property
    def model(self) -> str:
        """The single-FMU case's model (the stem of its _in.csv)."""
        found = sorted(self.folder.glob("*_in.csv"))
        if len(found) != 1:
            raise ReferenceError(f"{self.folder}: expected one <Model>_in.csv, found {len(found)}")
        return found[0].name[: -len("_in.csv")]


def find_cases(root: Path = REFERENCES, pattern: str | None = None) -> list[Case]:
    """Every case folder under root (a folder that holds a *_ref.csv), sorted by name."""
    if not root.is_dir():
        raise ReferenceError(f"reference folder '{root}' does not exist")
    folders = sorted({p.parent for p in root.rglob("*_ref.csv")})
    cases = [Case(root, f) for f in folders]
    if pattern:
        cases = [c for c in cases if matches(pattern, c.name) or matches(pattern, c.folder.name)]
    if not cases:
        raise ReferenceError(f"reference folder '{root}' holds no case" + (f" matching '{pattern}'" if pattern else ""))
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
        raise ReferenceError(f"{path}: not a scenario this version can run ({type(exc).__name__}: {exc})") from None


def scenario_text(case: DriveCase) -> str:
    """scenario.toml: what `read_scenario` reads back, and what `srm-cosim run` options it means."""
    s = case.scenario
    key = next(k for k, v in METHODS.items() if v == s.method)

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, float):
            return repr(v)
        return str(v)

    lines = [
        f"# {WRITTEN_BY}",
        f"# {case.describe()}",
        f"# the same run: srm-cosim run --method {key} --speed {profile_text(s.speed)} --load {profile_text(s.load)} "
        f"--stop-time {s.stop_time!r} --coupling {case.coupling} --pwm {s.pwm} --speed-mode {s.speed_mode}"
        + (f" --decimation {case.decimation}" if case.decimation > 1 else ""),
        f"method = {value(key)}",
        f"speed = {value(profile_text(s.speed))}  # rpm: a number, or <time>:<value> steps",
        f"load = {value(profile_text(s.load))}  # N.m",
        f"stop_time = {value(s.stop_time)}",
        f"step_size = {value(s.step_size)}",
        f"coupling = {value(case.coupling)}",
        f"pwm = {value(s.pwm)}",
        f"speed_mode = {value(s.speed_mode)}",
        f"control_mode = {value(s.control_mode)}",
        f"start_at_operating_point = {value(s.start_at_operating_point)}",
        f"decimation = {case.decimation}",
        "",
        "[record]  # the outputs recorded per FMU (every output when a list is missing)",
    ]
    for role, outputs in case.record().items():
        lines.append(f"{role} = [{', '.join(value(o) for o in outputs)}]")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------- roles
@dataclass(frozen=True)
class Interface:
    """What an FMU must declare to take a role in a case."""

    inputs: frozenset[str]
    outputs: frozenset[str]
    parameters: frozenset[str]

    def missing(self, md: ModelDescription) -> list[str]:
        causality = {v.name: v.causality for v in md.modelVariables}
        gaps = [f"input {n}" for n in sorted(self.inputs) if causality.get(n) != "input"]
        gaps += [f"output {n}" for n in sorted(self.outputs) if causality.get(n) != "output"]
        gaps += [f"parameter {n}" for n in sorted(self.parameters) if causality.get(n) not in ("parameter", "input")]
        return gaps


def interfaces(case: Case) -> dict[str, Interface]:
    """Per role of the case (the model of a single case; plant and controller in a closed loop)."""
    if not case.is_drive:
        model = case.model
        header = read_header(case.folder / f"{model}_in.csv")
        outputs = read_header(case.folder / f"{model}_ref.csv")
        options = read_options(case.folder / f"{model}_ref.opt")
        return {model: Interface(frozenset(header), frozenset(outputs), frozenset(options.start_values))}
    drive = read_scenario(case.folder / SCENARIO_FILE)
    cmap = default_map()
    scenario = drive.scenario
    parameters = {"plant": scenario.plant_parameters(), "controller": scenario.controller_parameters()}
    if drive.coupling == "gauss-seidel":
        parameters["controller"]["delay_compensation"] = False
    found = {}
    for role in ("plant", "controller"):
        inputs = {c.target for c in cmap.connections if c.target_fmu == role}
        inputs |= {s.variable for s in scenario.inputs() if s.fmu == role}
        produced = {c.source for c in cmap.connections if c.source_fmu == role}
        reference = case.folder / f"{role}_ref.csv"
        produced |= set(read_header(reference)) if reference.is_file() else set()
        found[role] = Interface(frozenset(inputs), frozenset(produced), frozenset(parameters[role]))
    return found


def read_header(path: Path) -> list[str]:
    """The signal names of a trace (its header without "time")."""
    if not path.is_file():
        raise ReferenceError(f"'{path}' does not exist")
    first = path.read_text().split("\n", 1)[0]
    names = [n.strip().strip('"') for n in first.split(",")]
    if not names or names[0] != "time":
        raise ReferenceError(f"{path}:1: the first column must be 'time'")
    return names[1:]


def usable_fmu(path: Path) -> ModelDescription:
    """The model description of an FMU verify can run, else ReferenceError with one line."""
    if not path.is_file():
        raise ReferenceError(f"FMU '{path}' does not exist")
    try:
        md = model_description(path)
    except Exception as exc:  # fmpy raises plain Exceptions of many kinds for a broken archive
        raise ReferenceError(
            f"'{path}' is not a readable FMU: {str(exc).splitlines()[0] if str(exc) else exc!r}"
        ) from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise ReferenceError(f"'{path}' is not an FMI 2.0 Co-Simulation FMU")
    return md


def our_fmus() -> dict[str, Path]:

    return {"plant": fmu_path(PLANT_MODEL), "controller": fmu_path(CONTROLLER_MODEL)}


def assign_roles(case: Case, given: Sequence[Path] | None) -> dict[str, Path] | None:
    """The FMU per role of the case: the first given FMU that declares the role's interface, ours
    elsewhere in a closed loop. None when no given FMU takes a role (the case does not apply)."""
    ours = our_fmus()
    roles = interfaces(case)
    if given is None:
        if case.is_drive:
            return {role: ours[role] for role in roles}
        return {ROLES.get(model, model): ours[ROLES[model]] for model in roles if model in ROLES}
    chosen: dict[str, Path] = {}
    for role, interface in roles.items():
        for path in given:
            if not interface.missing(model_description(path)):
                chosen[ROLES.get(role, role)] = path
                break
    if not chosen:
        return None
    if case.is_drive:
        return {role: chosen.get(role, ours[role]) for role in roles}
    return chosen


# ---------------------------------------------------------------------------------- checking
@dataclass
class CaseOutcome:
    case: Case
    fmus: dict[str, Path]
    reports: list[FileReport] = field(default_factory=list)
    error: str | None = None  # the run failed: an FMU error, or a result compare cannot use
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return self.error is None and all(r.passed for r in self.reports)


def run_case(
    case: Case,
    fmus: Mapping[str, Path],
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    coupling: str | None = None,
) -> dict[str, dict[str, np.ndarray]]:
    """Runs a case on the FMUs per role; per reference label, the result trace.

    overrides: extra parameters per role; coupling: instead of the case's (a closed loop)."""
    overrides = overrides or {}
    if not case.is_drive:
        model = case.model
        role = ROLES.get(model, model)
        options = read_options(case.folder / f"{model}_ref.opt")
        inputs = read_trace(case.folder / f"{model}_in.csv")
        outputs = read_header(case.folder / f"{model}_ref.csv")
        trace = run_single(fmus[role], options, inputs, outputs, name=role, overrides=overrides.get(role))
        return {model: trace}
    drive = read_scenario(case.folder / SCENARIO_FILE)
    run = run_drive(
        drive.scenario,
        plant=fmus["plant"],
        controller=fmus["controller"],
        coupling=coupling or drive.coupling,
        overrides={k: dict(v) for k, v in overrides.items()},
        decimation=drive.decimation,
        progress=False,
        record=drive.record(),
    )
    return {role: run.result.of(role) for role in run.result.signals}


def check_case(
    case: Case,
    fmus: Mapping[str, Path],
    mode: str = "strict",
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    coupling: str | None = None,
) -> CaseOutcome:
    """Runs a case and compares each FMU's trace with its reference, the case's options applying."""

    started = time.perf_counter()
    outcome = CaseOutcome(case, dict(fmus))
    try:
        results = run_case(case, fmus, overrides, coupling=coupling)
        for label, reference in case.references().items():
            options = read_options(reference.with_suffix(".opt"))
            if label not in results:
                raise CompareInputError(f"{case.name}: the run recorded nothing for {label}")
            outcome.reports.append(
                compare_traces(results[label], read_trace(reference), options, mode, label=f"{case.name}/{label}")
            )
    except (SimulationError, FmuCallError, CompareInputError) as exc:
        outcome.error = str(exc).splitlines()[0]
    outcome.seconds = time.perf_counter() - started
    return outcome


# ---------------------------------------------------------------------------------- writing
TOLERANCE_NOTE = (
    "Strict: the same build on the same platform; Tube: another compiler or platform (docs/reference-traces.md)"
)


def write_options(path: Path, options: Options, description: str) -> Path:
    return _write_options(path, options, "\n".join([WRITTEN_BY, description, TOLERANCE_NOTE]))


def start_value(fmu: Path, name: str) -> float:
    """A variable's start value in an FMU's model description (a parameter's default)."""
    var = next((v for v in model_description(fmu).modelVariables if v.name == name), None)
    if var is None or var.start is None:
        raise ReferenceError(f"{fmu}: no start value for '{name}'")
    return float(var.start)


def write_plant_case(out: Path, case: PlantCase, plant: Path) -> list[Path]:
    geometry = Geometry.of_fmu(plant)
    if geometry is None:
        raise ReferenceError(f"{plant} ships no machine data: the plant cases need its geometry")
    U_dc = start_value(plant, "U_dc")
    options = options_for(case.tolerances, 0.0, case.stop_time(geometry), STEP, case.start_values())
    inputs = case.inputs(geometry, U_dc)
    trace = run_single(plant, options, inputs, name="plant")
    folder = out / case.folder
    return [
        write_csv(folder / f"{case.model}_in.csv", inputs),
        write_csv(folder / f"{case.model}_ref.csv", trace),
        write_options(folder / f"{case.model}_ref.opt", options, case.describe(geometry, U_dc)),
    ]


def write_controller_case(out: Path, case: ControllerCase, plant: Path, controller: Path) -> list[Path]:
    drive = case.drive()
    run = run_drive(drive.scenario, plant=plant, controller=controller, progress=False, record=drive.record()).result
    scenario = drive.scenario
    plant_out, ctrl_out = run.of("plant"), run.of("controller")
    # the controller's inputs at t_k: the plant's outputs at t_k (Jacobi) and the scenario's
    inputs: dict[str, np.ndarray] = {"time": plant_out["time"]}
    for name in ("i[1]", "i[2]", "i[3]", "theta", "omega"):
        inputs[name] = plant_out[name]
    for signal in scenario.inputs():
        if signal.fmu == "controller":
            values = np.broadcast_to(np.asarray(signal.values, dtype=float), (len(inputs["time"]) - 1,))
            inputs[signal.variable] = np.append(values, values[-1])  # held at t_N
    options = options_for(case.tolerances, 0.0, scenario.stop_time, scenario.step_size, case.start_values())
    folder = out / case.folder
    return [
        write_csv(folder / f"{case.model}_in.csv", inputs),
        write_csv(folder / f"{case.model}_ref.csv", ctrl_out),
        write_options(folder / f"{case.model}_ref.opt", options, case.describe()),
    ]


def write_drive_case(out: Path, case: DriveCase, plant: Path, controller: Path) -> list[Path]:
    s = case.scenario
    run = run_drive(
        s,
        plant=plant,
        controller=controller,
        coupling=case.coupling,
        decimation=case.decimation,
        progress=False,
        record=case.record(),
    ).result
    folder = out / case.folder
    written = [folder / SCENARIO_FILE]
    folder.mkdir(parents=True, exist_ok=True)
    written[0].write_text(scenario_text(case))
    tolerances = {"plant": DRIVE_PLANT_TOLERANCES, "controller": DRIVE_CONTROLLER_TOLERANCES}
    for role in ("plant", "controller"):
        # StepSize is the coupling step; the rows are every decimation-th point of it
        options = options_for(tolerances[role], 0.0, s.stop_time, s.step_size)
        written.append(write_csv(folder / f"{role}_ref.csv", run.of(role)))
        described = f"{case.describe()}; the scenario: {SCENARIO_FILE}"
        written.append(write_options(folder / f"{role}_ref.opt", options, described))
    return written


def write_all(out: Path, plant: Path, controller: Path) -> list[Path]:
    """Writes every case from the given FMUs into out/ (files written anew, nothing removed)."""
    geometry = Geometry.of_fmu(plant)
    if geometry is None:
        raise ReferenceError(f"{plant} ships no machine data: the cases need its geometry")
    written: list[Path] = []
    for plant_case in PLANT_CASES:
        written += write_plant_case(out, plant_case, plant)
    for controller_case in CONTROLLER_CASES:
        written += write_controller_case(out, controller_case, plant, controller)
    for drive_case in drive_cases(geometry):
        written += write_drive_case(out, drive_case, plant, controller)
    return written


def update(out: Path = REFERENCES, plant: Path | None = None, controller: Path | None = None) -> tuple[int, int, int]:
    """Regenerates every case into out/: a file is rewritten only when its bytes change (so make
    does not rebuild the FMUs that ship it for nothing) and files of cases that no longer exist
    are removed. Returns (files written, unchanged, removed)."""
    fmus = our_fmus()
    plant, controller = plant or fmus["plant"], controller or fmus["controller"]
    for path in (plant, controller):
        usable_fmu(path)
    with tempfile.TemporaryDirectory() as staging:
        stage = Path(staging)
        fresh = {p.relative_to(stage) for p in write_all(stage, plant, controller)}
        changed = unchanged = 0
        for relative in sorted(fresh):
            target = out / relative
            data = (stage / relative).read_bytes()
            if target.is_file() and target.read_bytes() == data:
                unchanged += 1
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
            changed += 1
    removed = 0
    for top in (PLANT_MODEL, CONTROLLER_MODEL, DRIVE):
        for path in sorted((out / top).rglob("*")) if (out / top).is_dir() else []:
            if path.is_file() and path.relative_to(out) not in fresh:
                path.unlink()
                removed += 1
        for folder in sorted((out / top).rglob("*"), reverse=True) if (out / top).is_dir() else []:
            if folder.is_dir() and not any(folder.iterdir()):
                folder.rmdir()
    return changed, unchanged, removed


def copy_case(case: Case, out: Path) -> Case:
    """A copy of a case folder under out/ (the same relative name), to change in a test."""
    target = out / case.name
    shutil.copytree(case.folder, target)
    return Case(out, target)
