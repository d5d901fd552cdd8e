"""Running reference cases: an FMU alone on a case's inputs, or the closed loop of a drive case, and
the check of what it gives against the case's reference (srm-cosim verify)."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.model_description import ModelDescription

from srm_cosim.cosim.connections import ConnectionMap, FmuSpec
from srm_cosim.cosim.master import InputSignal, Master, SimulationError, step_count
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import default_map
from srm_cosim.fmi.fmu import FmuCallError, model_description
from srm_cosim.fmi.kinds import UnsupportedFmu, kind_of
from srm_cosim.locations import fmu_path
from srm_cosim.traces.cases import (
    CONTROLLER_MODEL,
    PLANT_MODEL,
)
from srm_cosim.traces.compare import (
    CompareInputError,
    FileReport,
    Options,
    compare_traces,
    read_options,
    read_trace,
)
from srm_cosim.traces.recorded import digest_notes, interface_of, read_recorded, recorded_fmus, run_recorded
from srm_cosim.traces.store import SCENARIO_FILE, Case, ReferenceCaseError, read_header, read_scenario

ROLES = {PLANT_MODEL: "plant", CONTROLLER_MODEL: "controller"}  # the master's FMU name per model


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
    """Per role of the case (the model of a single case; plant and controller in a closed loop;
    each FMU of the map, by its name, in a recorded case)."""
    if case.is_recorded:
        recorded = interface_of(read_recorded(case), case.references())
        return {fmu: Interface(*(frozenset(names) for names in sets)) for fmu, sets in recorded.items()}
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


def usable_fmu(path: Path) -> ModelDescription:
    """The model description of an FMU verify can run, else ReferenceCaseError with one line."""
    if not path.is_file():
        raise ReferenceCaseError(f"FMU '{path}' does not exist")
    try:
        md = model_description(path)
    except Exception as exc:  # fmpy raises plain Exceptions of many kinds for a broken archive
        raise ReferenceCaseError(
            f"'{path}' is not a readable FMU: {str(exc).splitlines()[0] if str(exc) else exc!r}"
        ) from None
    try:
        kind_of(path, md)
    except UnsupportedFmu as exc:
        raise ReferenceCaseError(str(exc)) from None
    return md


def our_fmus() -> dict[str, Path]:
    return {"plant": fmu_path(PLANT_MODEL), "controller": fmu_path(CONTROLLER_MODEL)}


def assign_roles(case: Case, given: Sequence[Path] | None) -> dict[str, Path] | None:
    """The FMU per role of the case: the first given FMU that declares the role's interface, ours
    elsewhere in a closed loop, the case's own in a recorded case. None when no given FMU takes a
    role (the case does not apply)."""
    if case.is_recorded:
        return _recorded_roles(case, given)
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


def _recorded_roles(case: Case, given: Sequence[Path] | None) -> dict[str, Path] | None:
    """A recorded case's FMUs: the given FMU that declares an FMU's interface in its place, the
    file the case's map names elsewhere (which must exist)."""
    run = read_recorded(case)
    if given is None:
        return recorded_fmus(case, run)
    chosen: dict[str, Path] = {}
    for fmu, interface in interfaces(case).items():
        path = next((p for p in given if not interface.missing(model_description(p))), None)
        if path is not None:
            chosen[fmu] = path
    return recorded_fmus(case, run, chosen) if chosen else None


# ---------------------------------------------------------------------------------- checking
@dataclass
class CaseOutcome:
    case: Case
    fmus: dict[str, Path]
    reports: list[FileReport] = field(default_factory=list)
    error: str | None = None  # the run failed: an FMU error, or a result compare cannot use
    notes: list[str] = field(default_factory=list)  # e.g. an FMU that is not the file recorded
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
    if case.is_recorded:
        recorded = read_recorded(case)
        if overrides or coupling:
            merged = {fmu: {**recorded.overrides.get(fmu, {}), **extra} for fmu, extra in overrides.items()}
            recorded = dataclasses.replace(
                recorded, overrides={**recorded.overrides, **merged}, coupling=coupling or recorded.coupling
            )
        result = run_recorded(recorded, fmus)
        return {fmu: result.of(fmu) for fmu in result.signals}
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
    if case.is_recorded:
        outcome.notes = digest_notes(read_recorded(case), fmus)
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
