"""Writing the reference cases (srm-cosim reference --update): each case run on the FMUs of the
checkout, its inputs, reference and options written, the tolerances noted."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from srm_cosim.cosim.results import write_csv
from srm_cosim.drive.run import run_drive
from srm_cosim.fmi.fmu import model_description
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
)
from srm_cosim.traces.compare import (
    Options,
)
from srm_cosim.traces.compare import write_options as _write_options
from srm_cosim.traces.run import our_fmus, run_single, usable_fmu
from srm_cosim.traces.store import REFERENCES, SCENARIO_FILE, WRITTEN_BY, ReferenceCaseError, scenario_text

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
        raise ReferenceCaseError(f"{fmu}: no start value for '{name}'")
    return float(var.start)


def write_plant_case(out: Path, case: PlantCase, plant: Path) -> list[Path]:
    geometry = Geometry.of_fmu(plant)
    if geometry is None:
        raise ReferenceCaseError(f"{plant} ships no machine data: the plant cases need its geometry")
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
    options = options_for(case.tolerances, 0.0, scenario.length, scenario.step_size, case.start_values())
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
        options = options_for(tolerances[role], 0.0, s.length, s.step_size)
        written.append(write_csv(folder / f"{role}_ref.csv", run.of(role)))
        described = f"{case.describe()}; the scenario: {SCENARIO_FILE}"
        written.append(write_options(folder / f"{role}_ref.opt", options, described))
    return written


def write_all(out: Path, plant: Path, controller: Path) -> list[Path]:
    """Writes every case from the given FMUs into out/ (files written anew, nothing removed)."""
    geometry = Geometry.of_fmu(plant)
    if geometry is None:
        raise ReferenceCaseError(f"{plant} ships no machine data: the cases need its geometry")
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
