"""The units of a reference's signals. A trace CSV has none: they are in the model description of
the FMU the reference case was recorded from (a single-FMU case: its model, one of ours; a closed
loop: our plant and controller; a recorded case: the FMU its map names). A CSV outside a case,
or a case whose FMU cannot be read, has no known units: the figures say "unit unknown" rather
than guess."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from srm_cosim.errors import SrmCosimError
from srm_cosim.fmi.fmu import model_description
from srm_cosim.locations import MODELS, fmu_path
from srm_cosim.traces.cases import CONTROLLER_MODEL, PLANT_MODEL
from srm_cosim.traces.compare import REFERENCE_SUFFIX, FileReport
from srm_cosim.traces.recorded import read_recorded
from srm_cosim.traces.store import Case

UNKNOWN = "unit unknown"  # the signal's unit cannot be known: a plain CSV, an FMU that cannot be read
NONE_DECLARED = "no unit declared"  # the FMU declares the variable without a unit (an Integer, say)
DRIVE_ROLES = {"plant": PLANT_MODEL, "controller": CONTROLLER_MODEL}


def case_fmu(reference: Path) -> Path | None:
    """The FMU a reference `<label>_ref.csv` was recorded from, when its folder is a case; None
    when it is not (a CSV of your own) or the case does not name one for the label."""
    if not reference.name.endswith(f"{REFERENCE_SUFFIX}.csv"):
        return None
    label = reference.name[: -len(f"{REFERENCE_SUFFIX}.csv")]
    case = Case(reference.parent.parent, reference.parent)
    if case.is_recorded:
        try:
            spec = read_recorded(case).cmap.fmus.get(label)
        except SrmCosimError:
            return None
        return spec.path if spec is not None else None
    if case.is_drive:
        return fmu_path(DRIVE_ROLES[label]) if label in DRIVE_ROLES else None
    if label in MODELS and (reference.parent / f"{label}_in.csv").is_file():
        return fmu_path(label)
    return None


def reference_units(reference: Path) -> dict[str, str] | None:
    """Per variable of the reference's FMU, its unit (its own, else its type's; NONE_DECLARED when
    it declares none). None when the FMU is not known or cannot be read."""
    fmu = case_fmu(Path(reference))
    if fmu is None or not fmu.is_file():
        return None
    try:
        md = model_description(fmu)
    except SrmCosimError:
        return None
    units = {}
    for var in md.modelVariables:
        declared = var.declaredType
        unit = var.unit or (declared.unit if declared is not None else None)
        units[var.name] = unit or NONE_DECLARED
    return units


def attach_units(reports: Sequence[FileReport]) -> list[FileReport]:
    """The reports with their signals' units (FileReport.units) from each reference's FMU; a
    report whose units cannot be known keeps none (its figures say "unit unknown")."""
    for report in reports:
        if report.reference_path is not None:
            found = reference_units(report.reference_path) or {}
            report.units = {s.name: found[s.name] for s in report.signals if s.name in found}
    return list(reports)


def unit_of(report: FileReport, signal: str) -> str:
    """The unit a figure or table shows for a signal: the FMU's, or UNKNOWN."""
    return report.units.get(signal, UNKNOWN)
