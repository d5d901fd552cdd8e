"""Reference cases recorded from any run (`srm-cosim reference --record NAME`): a connection map
with FMUs of any names and roles, a scenario and the options of `srm-cosim run`, kept in the
layout of the drive cases so that `srm-cosim verify --references` runs them with ours:

    <family>/<name>/scenario.toml    the scenario, the run options, each FMU's model and sha256
    <family>/<name>/map.toml         the map the case ran, its FMU paths relative to this folder
    <family>/<name>/<fmu>_ref.csv    every output of every FMU of the map, one file per FMU
    <family>/<name>/<fmu>_ref.opt    its options and tolerances (yours to edit; kept on re-recording)
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.cosim.connections import ConnectionMap, MapError, load_map
from srm_cosim.cosim.results import Result, write_csv
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import model_description
from srm_cosim.traces.cases import STRICT_ATOL, STRICT_RTOL, Tolerance, options_for
from srm_cosim.traces.compare import read_options, write_options
from srm_cosim.traces.store import (
    MAP_FILE,
    SCENARIO_FILE,
    Case,
    ReferenceCaseError,
    read_header,
    read_scenario,
    run_options,
    scenario_lines,
    toml_value,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

FAMILY = "recorded"  # the family of a case named without one (--record NAME)
OURS = ("SRMPlant", "DPTCController", "drive")  # the shipped families: `reference --update` rewrites them
# The tube of a user's FMU: we cannot know its spreads across compilers and platforms, so each
# Real signal gets 1e-6 of its largest magnitude in the reference (rounded up to a power of ten,
# at least STRICT_ATOL). That is 50 times the largest cross-platform spread we measured on our
# FMUs (2e-8 relative, omega_lim under fused multiply-add over 0.45 s of closed loop) and 100
# times below what R +1 % did to the weakest signal R acts on (1e-4 relative). Integer and
# Boolean outputs must be equal. The .opt is the user's to widen or narrow.
TUBE_SHARE = 1e-6
WRITTEN_BY = "written by `srm-cosim reference --record`; record again rather than edit the traces"
OPT_NOTE = (
    "Strict: the same build on the same platform; Tube: 1e-6 of each signal's largest magnitude, for another "
    "compiler or platform: edit these lines to your FMUs' spreads (kept when the case is recorded again)"
)


@dataclass(frozen=True)
class RecordedRun:
    """What a recorded case runs: a map, a scenario, and the options of `srm-cosim run`."""

    scenario: Scenario
    cmap: ConnectionMap
    coupling: str = "jacobi"
    decimation: int = 1
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)  # --set, per FMU name
    allow_unit_mismatch: bool = False
    digests: Mapping[str, str] = field(default_factory=dict)  # FMU name -> sha256 of the file recorded
    ssp: Path | None = None  # the SSP archive the map and scenario come from (--ssp), else a map
    parameter_set: str | None = None  # with ssp: --parameter-set

    @property
    def apply_scenario(self) -> bool:
        """An SSP's map carries every start value itself (as `srm-cosim run --ssp` runs it)."""
        return self.ssp is None

    def with_fmus(self, fmus: Mapping[str, Path]) -> ConnectionMap:
        """The map with some of its FMUs' files replaced (per FMU name)."""
        specs = {
            name: dataclasses.replace(spec, path=fmus.get(name, spec.path)) for name, spec in self.cmap.fmus.items()
        }
        return dataclasses.replace(self.cmap, fmus=specs)


def fmu_digest(path: Path) -> str:
    """The sha256 of an FMU file: which build a case ran."""
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def run_recorded(run: RecordedRun, fmus: Mapping[str, Path] | None = None, kernel: str | None = None) -> Result:
    """Runs the case's map (some FMUs replaced, per FMU name) on its scenario, every output recorded."""
    return run_drive(
        run.scenario,
        cmap=run.with_fmus(fmus or {}),
        coupling=run.coupling,
        overrides=copy.deepcopy({name: dict(values) for name, values in run.overrides.items()}),
        decimation=run.decimation,
        progress=False,
        allow_unit_mismatch=run.allow_unit_mismatch,
        kernel=kernel,
        apply_scenario=run.apply_scenario,
    ).result


# ---------------------------------------------------------------------------------- writing
def _relative(path: Path, folder: Path) -> str:
    """An FMU path as the case's map names it: relative to the case folder (a checkout moves as a
    whole), absolute where no relative path exists (another drive)."""
    try:  # abspath, not resolve: a symlinked folder of the checkout stays as the user has it
        return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(folder))).as_posix()
    except ValueError:
        return Path(os.path.abspath(path)).as_posix()


def _inline(values: Mapping[str, Any]) -> str:
    return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in values.items()) + " }"


def map_text(cmap: ConnectionMap, folder: Path) -> str:
    """map.toml: the map as `load_map` reads it back, FMU paths relative to `folder`."""
    lines = [f"# {WRITTEN_BY}", f"# the connection map of the case, from {cmap.origin}"]
    for name, spec in cmap.fmus.items():
        lines += ["", f"[fmus.{json.dumps(name)}]", f"path = {json.dumps(_relative(spec.path, folder))}"]
        lines += [
            f"{key} = {_inline(values)}"
            for key, values in (("parameters", spec.parameters), ("inputs", spec.inputs))
            if values
        ]
    sources: dict[str, list[str]] = {}
    for c in cmap.connections:
        sources.setdefault(f"{c.source_fmu}.{c.source}", []).append(f"{c.target_fmu}.{c.target}")
    lines += ["", "[connections]"] + [f"{json.dumps(s)} = {toml_value(t)}" for s, t in sources.items()]
    coupling = {"mode": cmap.coupling, "order": cmap.order, "step_size": cmap.step_size}
    if any(v is not None for v in coupling.values()):
        lines += ["", "[coupling]"] + [f"{k} = {toml_value(v)}" for k, v in coupling.items() if v is not None]
    if cmap.roles:
        lines += ["", "[roles]"] + [f"{role} = {json.dumps(fmu)}" for role, fmu in cmap.roles.items()]
    return "\n".join(lines) + "\n"


def scenario_file_text(name: str, run: RecordedRun, folder: Path) -> str:
    """scenario.toml of a recorded case: the scenario's keys, the run options, the FMU files."""
    s = run.scenario
    sets = "".join(f" --set {fmu}.{k}={v}" for fmu, values in run.overrides.items() for k, v in values.items())
    if run.ssp is None:
        same = f"--connections {MAP_FILE} {run_options(s, run.coupling, run.decimation)}"
        source = [f"map = {json.dumps(MAP_FILE)}  # the connection map, beside this file"]
    else:
        ssp = _relative(run.ssp, folder)
        chosen = f" --parameter-set {run.parameter_set}" if run.parameter_set else ""
        same = f"--ssp {ssp}{chosen} --stop-time {s.stop_time!r} --coupling {run.coupling}"
        source = [f"ssp = {json.dumps(ssp)}  # the SSP archive (relative to this folder): its map, start values"]
        source += [f"parameter_set = {json.dumps(run.parameter_set)}"] if run.parameter_set else []
        source += [f'ssp_sha256 = "{fmu_digest(run.ssp)}"']
    lines = [
        f"# written by `srm-cosim reference --record {name}`; record it again rather than edit the traces",
        f"# the same run: srm-cosim run {same}{sets}",
        'kind = "recorded"  # a case recorded from any map, run as srm-cosim run runs it',
        *source,
        *scenario_lines(s, run.coupling, run.decimation),
        f"allow_unit_mismatch = {toml_value(run.allow_unit_mismatch)}",
        "",
        "[set]  # --set FMU.VAR=VALUE, per FMU of the map",
        *(f"{json.dumps(fmu)} = {_inline(values)}" for fmu, values in run.overrides.items() if values),
    ]
    for fmu, spec in run.cmap.fmus.items():
        lines += ["", f"[fmus.{json.dumps(fmu)}]  # the file the case was recorded with"]
        lines += [f"model = {json.dumps(model_description(spec.path).modelName)}", f'sha256 = "{run.digests[fmu]}"']
    return "\n".join(lines) + "\n"


def _pattern(name: str) -> str:
    """A signal name as an .opt pattern: a comma or a '#' would end the field, '?' matches it."""
    return name.replace(",", "?").replace("#", "?")


def default_tolerances(trace: Mapping[str, np.ndarray], integers: set[str]) -> list[Tolerance]:
    """Per recorded signal: strict last-bit noise; a tube of TUBE_SHARE of its largest magnitude."""
    tolerances: list[Tolerance] = []
    for name, values in trace.items():
        if name == "time":
            continue
        if name in integers:
            tolerances.append((_pattern(name), 0.0, 0.0, 0.0, 0.0))
            continue
        peak = float(np.max(np.abs(values))) if len(values) else 0.0
        dy = max(STRICT_ATOL, 10.0 ** math.ceil(math.log10(TUBE_SHARE * peak))) if peak > 0 else STRICT_ATOL
        tolerances.append((_pattern(name), STRICT_ATOL, STRICT_RTOL, 0.0, dy))
    return tolerances


def _write_reference(folder: Path, label: str, trace: dict[str, np.ndarray], run: RecordedRun) -> list[Path]:
    fmu = run.cmap.fmus[label].path
    integers = {
        v.name for v in model_description(fmu).modelVariables if v.type in ("Integer", "Boolean", "Enumeration")
    }
    s = run.scenario
    options = options_for(default_tolerances(trace, integers), 0.0, s.length, s.step_size)
    existing = folder / f"{label}_ref.opt"
    if existing.is_file():  # the user's tolerances outlive a new recording
        kept = read_options(existing)
        options = dataclasses.replace(options, strict=kept.strict, tube=kept.tube)
    model = model_description(fmu).modelName
    described = f"{WRITTEN_BY}\n{label} ({model}) in the map {MAP_FILE}; the scenario: {SCENARIO_FILE}\n{OPT_NOTE}"
    return [write_csv(folder / f"{label}_ref.csv", trace), write_options(existing, options, described)]


def case_folder(out: Path, name: str) -> Path:
    """Where --record NAME goes: out/<family>/<name>, the family `recorded` unless NAME has one."""
    parts = Path(name).parts
    if (
        not parts
        or len(parts) > 2
        or any(p in ("..", ".") or p != p.strip() for p in parts)
        or Path(name).is_absolute()
    ):
        raise ReferenceCaseError(f"--record {name}: expected a case name, NAME or FAMILY/NAME, e.g. my_drive_400rpm")
    if len(parts) == 2 and parts[0] in OURS:
        raise ReferenceCaseError(f"--record {name}: {parts[0]} is a family of the shipped cases; choose another")
    return out.joinpath(*parts) if len(parts) == 2 else out / FAMILY / parts[0]


def record_case(out: Path, name: str, run: RecordedRun, kernel: str | None = None) -> tuple[Case, list[Path]]:
    """Runs the map on its scenario and writes the case into out/<family>/<name>/ (replacing a
    case recorded there before, its tolerance lines kept). Returns the case and its files."""
    folder = case_folder(out, name)
    missing = [f"{fmu} ({spec.path})" for fmu, spec in run.cmap.fmus.items() if not spec.path.is_file()]
    if missing:
        raise MapError(f"the map's FMU {', '.join(missing)} does not exist")
    run = dataclasses.replace(run, digests={fmu: fmu_digest(spec.path) for fmu, spec in run.cmap.fmus.items()})
    result = run_recorded(run, kernel=kernel)
    folder.mkdir(parents=True, exist_ok=True)
    for stale in sorted(folder.glob("*_ref.csv")):
        if stale.name[: -len("_ref.csv")] not in result.signals:
            stale.unlink()
            stale.with_suffix(".opt").unlink(missing_ok=True)
    written = [folder / SCENARIO_FILE]
    written[0].write_text(scenario_file_text(name, run, folder))
    if run.ssp is None:
        written.append(folder / MAP_FILE)
        written[1].write_text(map_text(run.cmap, folder))
    else:  # the SSP is the map: a map.toml beside it would be a second, stale description
        (folder / MAP_FILE).unlink(missing_ok=True)
    for label in result.signals:
        written += _write_reference(folder, label, result.of(label), run)
    return Case(out, folder), written


# ---------------------------------------------------------------------------------- reading
def read_recorded(case: Case) -> RecordedRun:
    """A recorded case's run, as scenario.toml and map.toml describe it."""
    path = case.folder / SCENARIO_FILE
    drive = read_scenario(path)
    try:
        data = tomllib.loads(path.read_text())
        overrides = {fmu: dict(values) for fmu, values in data.get("set", {}).items()}
        digests = {fmu: str(entry["sha256"]) for fmu, entry in data.get("fmus", {}).items()}
        allow = bool(data.get("allow_unit_mismatch", False))
        ssp = case.folder / data["ssp"] if "ssp" in data else None
        parameter_set = data.get("parameter_set")
    except (tomllib.TOMLDecodeError, KeyError, TypeError, AttributeError) as exc:
        raise ReferenceCaseError(
            f"{path}: not a recorded case this version can run ({type(exc).__name__}: {exc})"
        ) from None
    scenario = drive.scenario
    try:
        if ssp is None:
            cmap = load_map(case.folder / MAP_FILE)
        else:
            cmap, scenario = _open_ssp(case, ssp, parameter_set, scenario.length)
    except UserError as exc:
        raise ReferenceCaseError(f"{case.name}: {str(exc).splitlines()[0]}") from None
    fields = (drive.coupling, drive.decimation, overrides, allow, digests, ssp, parameter_set)
    return RecordedRun(scenario, cmap, *fields)


# An SSP is read by interop, a sibling layer that traces does not import: the command that runs
# the cases (srm_cosim.cli.traces) hands its reader in. Python code that verifies SSP cases does
# the same: use_ssp_reader(lambda path, name, stop: ...) returning (the map, the scenario).
SspReader = Callable[[Path, str | None, float], tuple[ConnectionMap, Scenario]]
_ssp_readers: list[SspReader] = []


def use_ssp_reader(reader: SspReader) -> None:
    """How the cases recorded from an SSP read it: (archive, parameter set, stop time) -> (map, scenario)."""
    _ssp_readers[:] = [reader]


def _open_ssp(case: Case, ssp: Path, parameter_set: str | None, stop_time: float) -> tuple[ConnectionMap, Scenario]:
    if not ssp.is_file():
        raise ReferenceCaseError(f"SSP '{os.path.normpath(ssp)}' does not exist (the case was recorded from it)")
    if not _ssp_readers:
        raise ReferenceCaseError("a case recorded from an SSP needs its reader: traces.recorded.use_ssp_reader")
    return _ssp_readers[0](ssp, parameter_set, stop_time)


def recorded_fmus(case: Case, run: RecordedRun, given: Mapping[str, Path] | None = None) -> dict[str, Path]:
    """The FMU per FMU name of the case: a given one, else the file its map names, which must
    exist (else ReferenceCaseError, one line naming it and the build it was)."""
    fmus = {}
    for fmu, spec in run.cmap.fmus.items():
        path = (given or {}).get(fmu, spec.path)
        if not path.is_file():
            digest = run.digests.get(fmu, "?")[:12]
            raise ReferenceCaseError(
                f"{case.name}: FMU {fmu} '{os.path.normpath(path)}' does not exist (recorded with sha256 {digest}...; "
                f"build it there, or change its path in {case.folder / MAP_FILE})"
            )
        fmus[fmu] = path
    return fmus


def digest_notes(run: RecordedRun, fmus: Mapping[str, Path]) -> list[str]:
    """Which FMUs are not the files the case was recorded with (a rebuild, another FMU)."""
    notes = []
    for fmu, path in sorted(fmus.items()):
        recorded = run.digests.get(fmu)
        if recorded is not None and path.is_file() and fmu_digest(path) != recorded:
            notes.append(f"{fmu} is not the file recorded (sha256 {recorded[:12]}...)")
    return notes


def interface_of(run: RecordedRun, references: Mapping[str, Path]) -> dict[str, tuple[set[str], set[str], set[str]]]:
    """Per FMU name: the inputs its connections feed, the outputs it records or feeds, the
    parameters the map and --set give it (what a given FMU must declare to take its place)."""
    found = {}
    for fmu, spec in run.cmap.fmus.items():
        inputs = {c.target for c in run.cmap.connections if c.target_fmu == fmu} | set(spec.inputs)
        outputs = {c.source for c in run.cmap.connections if c.source_fmu == fmu}
        if fmu in references:
            outputs |= set(read_header(references[fmu]))
        parameters = set(spec.parameters) | set(run.overrides.get(fmu, {}))
        found[fmu] = (inputs, outputs, parameters)
    return found
