"""A plant FMU we did not write, swapped in with a copy of the default map (issue 20): built by
pythonfmu (PyPI, a third-party FMI 2.0 Co-Simulation exporter) from tests/foreign/srm_plant.py,
an independent model of the 12/8 machine with the drive's interface and none of SRMPlant's per-step
statistics. The run's figures of merit are sampled (marked so, checked against numpy over the
recorded CSV), the missing statistics are named, the figures are drawn; a variant of the plant
without each figure signal (its output under another name) still runs, prints what can be
computed, names what is missing and draws its figures without a warning."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import tomllib

from srm_cosim.cli import main
from srm_cosim.cosim.connections import load_map
from srm_cosim.drive.metrics import figures_of_merit
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.machine.geometry import Geometry
from srm_cosim.machine.speed import rpm_to_rad_per_s
from srm_cosim.traces.compare import read_trace

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "tests" / "foreign" / "srm_plant.py"
DEFAULT_MAP = ROOT / "docs" / "examples" / "default_map.toml"
EXACT = ("T_e_mean", "T_e_min", "T_e_max", "T_e_sq_mean", "i_sq_mean")
# the plant's outputs a variant names otherwise: the figures no longer find them
VARIANTS = {
    "T_e": {"T_e": "torque"},
    "currents": {"i[1]": "current[1]", "i[2]": "current[2]", "i[3]": "current[3]"},
    "theta": {"theta": "angle"},
    "omega": {"omega": "speed"},
    "theta and omega": {"theta": "angle", "omega": "speed"},
}


def _build(folder: Path, rename: dict[str, str]) -> Path:
    """The pythonfmu build of the plant with its outputs renamed; pytest.skip when it cannot."""
    folder.mkdir(parents=True, exist_ok=True)
    script = folder / "srm_plant.py"
    text = SOURCE.read_text()
    assert "RENAME: dict[str, str] = {}" in text
    script.write_text(text.replace("RENAME: dict[str, str] = {}", f"RENAME: dict[str, str] = {rename!r}"))
    exporter = shutil.which("pythonfmu") or str(Path(sys.executable).with_name("pythonfmu"))
    try:
        done = subprocess.run(
            [exporter, "build", "-f", str(script), "-d", str(folder)], capture_output=True, text=True, timeout=120
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        pytest.skip(f"pythonfmu cannot build here ({exc}): pip install pythonfmu (the test extra)")
    fmu = folder / "LinearSRMPlant.fmu"
    if done.returncode != 0 or not fmu.is_file():
        pytest.skip(f"pythonfmu cannot build here: {done.stderr.strip()[-300:]}")
    return fmu


@pytest.fixture(scope="session")
def foreign_plants(tmp_path_factory) -> dict[str, Path]:
    """The plant FMU (key "") and its variants, built by pythonfmu; skipped when pythonfmu is not
    installed or its FMUs do not load in this process (they load libpython)."""
    pytest.importorskip("pythonfmu", reason="pythonfmu (PyPI, the test extra) builds the third-party plant FMU")
    fmpy = pytest.importorskip("fmpy")
    folder = tmp_path_factory.mktemp("foreign")
    plants = {"": _build(folder / "plant", {})}
    try:
        fmpy.simulate_fmu(str(plants[""]), stop_time=2e-4, step_size=1e-4, output=["T_e"])
    except Exception as exc:  # noqa: BLE001 - whatever keeps the FMU from running here
        pytest.skip(f"the pythonfmu plant does not run in-process with fmpy here: {exc}")
    for key, rename in VARIANTS.items():
        plants[key] = _build(folder / key.replace(" ", "_"), rename)
    return plants


def foreign_map(folder: Path, plant: Path, rename: dict[str, str] | None = None) -> Path:
    """A copy of docs/examples/default_map.toml with the plant swapped: its path, its parameters
    (it has speed_mode, not SRMPlant's pwm_mode) and, for a variant, its outputs' names."""
    text = DEFAULT_MAP.read_text()
    text = text.replace("../../dist/SRMPlant.fmu", str(plant)).replace(
        "../../dist/DPTCController.fmu", str(ROOT / "dist" / "DPTCController.fmu")
    )
    text = text.replace("parameters = { pwm_mode = 1, speed_mode = 0 }", "parameters = { speed_mode = 0 }")
    for old, new in (rename or {}).items():
        text = text.replace(f'"plant.{old}"', f'"plant.{new}"')
    path = folder / "map.toml"
    path.write_text(text)
    tomllib.loads(text)  # still a map
    return path


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["run", "--quiet", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def independent_figures(plant: dict[str, np.ndarray], period: float, omega_ref: float) -> dict[str, float]:
    """torque-control.md's figures over the recorded points, numpy only: the steps of the whole
    electrical periods after the first 30 % of the rotor's travel (a row is the end of its step)."""
    theta, time = plant["theta"], plant["time"]
    start = theta[0] + 0.3 * (theta[-1] - theta[0])
    first = math.ceil(start / period) * period
    last = first + math.floor((theta[-1] - first) / period) * period
    step_start = np.concatenate([[-np.inf], theta[:-1]])
    rows = (step_start >= first - 1e-12) & (theta <= last + 1e-12)
    T = plant["T_e"][rows]
    currents = np.stack([plant[f"i[{p}]"][rows] for p in (1, 2, 3)])
    T_avg = T.mean()
    return {
        "T_avg": T_avg,
        "K_pk": (T.max() - T.min()) / T_avg * 100,
        "K_rms": T.std() / T_avg * 100,
        "I_cu": math.sqrt(np.mean(np.sum(currents**2, axis=0))),
        "i_peak": currents.max(),
        "speed_error": (plant["omega"][rows].mean() - omega_ref) * 60 / (2 * math.pi),
        "periods": round((last - first) / period),
        "window": time[np.flatnonzero(rows)[-1]] - time[np.flatnonzero(rows)[0] - 1],
    }


def test_the_third_party_plant_runs_with_a_copy_of_the_default_map(capsys, tmp_path, foreign_plants):
    cmap = foreign_map(tmp_path, foreign_plants[""])
    code, out, err = run_cli(capsys, "--connections", str(cmap), "--output", str(tmp_path / "out"))
    assert code == 0, err
    assert "Traceback" not in out + err and "internal error" not in err and "warning" not in err
    assert "FMUs: plant LinearSRMPlant" in out
    figures = out.splitlines()[2]
    for name in ("T_avg", "K_pk", "K_rms", "I_cu"):
        assert f"{name} " in figures and figures.count("(sampled)") == 4, figures
    assert "n/a" not in figures
    assert (
        "note: figures of merit: T_avg, K_pk, K_rms, I_cu are sampled, from the values at the communication "
        "points (10 kHz): the plant (plant, LinearSRMPlant) has no outputs 'T_e_mean', 'T_e_min', 'T_e_max', "
        "'T_e_sq_mean', 'i_sq_mean' (the exact per-step statistics)"
    ) in out
    assert (tmp_path / "out" / "drive.png").stat().st_size > 10_000


def test_the_sampled_figures_agree_with_numpy_over_the_recorded_traces(tmp_path, foreign_plants):
    scenario = Scenario(method=4)
    run = run_drive(scenario, cmap=load_map(foreign_map(tmp_path, foreign_plants[""])), progress=False)
    run.result.write_csv(tmp_path)
    plant = {k: np.asarray(v) for k, v in read_trace(tmp_path / "plant.csv").items()}
    assert not set(EXACT) & set(plant)
    period = Geometry.of_fmu(ROOT / "dist" / "DPTCController.fmu").electrical_period
    expected = independent_figures(plant, period, rpm_to_rad_per_s(400.0))
    f = run.figures
    assert f is not None and f.sampled == ("T_avg", "K_pk", "K_rms", "I_cu") and f.absent == ()
    for name, value in expected.items():
        assert getattr(f, name) == pytest.approx(value, rel=1e-9, abs=1e-9), name
    # the machine is the same, the models are not: the operating point agrees, the ripple is its own
    assert f.T_avg == pytest.approx(5.21, abs=0.05) and f.I_cu == pytest.approx(5.24, abs=0.1)
    assert 0 < f.K_pk < 30 and f.periods >= 4


def test_our_plant_keeps_its_exact_figures(capsys, tmp_path):
    code, out, err = run_cli(capsys, "--no-plot", "--output", str(tmp_path))
    assert code == 0, err
    assert "  T_avg 5.209 N.m  K_pk 7.6 %  K_rms 1.48 %  I_cu 5.2403 A  peak current 5.89 A" in out
    assert "sampled" not in out
    run = run_drive(Scenario(method=4), progress=False)
    assert run.figures is not None and run.figures.sampled == () and run.figures.absent == ()
    # the exact statistics, not the samples: the same run's sampled T_e gives another K_pk
    plant = run.signals_of("plant")
    assert plant is not None and run.geometry is not None
    sampled = figures_of_merit(
        {k: v for k, v in plant.items() if k not in EXACT}, run.geometry.electrical_period, window=run.window
    )
    assert sampled.sampled == ("T_avg", "K_pk", "K_rms", "I_cu")
    assert sampled.K_pk < run.figures.K_pk and sampled.T_avg == pytest.approx(run.figures.T_avg, rel=1e-2)


@pytest.mark.parametrize(
    "variant, printed, absent, named",
    [
        (
            "T_e",
            "T_avg n/a  K_pk n/a  K_rms n/a  I_cu ",
            "no T_avg, K_pk, K_rms: the plant (plant, LinearSRMPlant) has no outputs 'T_e', 'T_e_mean'",
            None,
        ),
        (
            "currents",
            "(sampled)  I_cu n/a  peak current n/a  speed error ",
            "no I_cu, peak current: the plant (plant, LinearSRMPlant) has no outputs 'i[1]', 'i[2]', 'i[3]'",
            None,
        ),
        (
            "theta",
            "I_cu ",
            None,
            "has no output 'theta': the window's electrical periods are counted on the integral of omega",
        ),
        (
            "omega",
            "speed error n/a  (",
            "no speed error: the plant (plant, LinearSRMPlant) has no output 'omega'",
            None,
        ),
        (
            "theta and omega",
            "speed error n/a  (no rotor angle: ",
            "no speed error: the plant (plant, LinearSRMPlant) has no output 'omega'",
            "has no outputs 'theta', 'omega': no rotor angle, so the window is the last 70 % of the run",
        ),
    ],
)
def test_a_plant_without_a_figure_signal_gets_the_rest(
    capsys, tmp_path, foreign_plants, variant, printed, absent, named
):
    cmap = foreign_map(tmp_path, foreign_plants[variant], VARIANTS[variant])
    out_folder = tmp_path / "out"
    with warnings.catch_warnings(record=True) as caught:  # every warning, of matplotlib or ours
        warnings.simplefilter("always")
        code, out, err = run_cli(capsys, "--connections", str(cmap), "--output", str(out_folder), "--plot", "both")
    assert code == 0, err
    assert [str(w.message) for w in caught] == []
    assert "Traceback" not in out + err and "internal error" not in err and "warning" not in err
    figures = out.splitlines()[2]
    assert printed in figures and "(sampled)" in figures, figures
    if absent is not None:
        assert f"note: figures of merit: {absent}" in out, out
    if named is not None:
        assert named in out, out
    assert (out_folder / "drive.png").stat().st_size > 10_000
    assert (out_folder / "drive_overview.png").stat().st_size > 10_000


def test_the_two_plants_sampled_alike_agree(tmp_path, foreign_plants):
    """The same machine in two independent models (ours: tables, carrier PWM, exact statistics;
    theirs: the analytic magnetisation, average PWM): their sampled figures agree closely."""
    ours = run_drive(Scenario(method=4), progress=False)
    theirs = run_drive(Scenario(method=4), cmap=load_map(foreign_map(tmp_path, foreign_plants[""])), progress=False)
    plant = ours.signals_of("plant")
    assert plant is not None and ours.geometry is not None and theirs.figures is not None
    sampled = figures_of_merit(
        {k: v for k, v in plant.items() if k not in EXACT}, ours.geometry.electrical_period, window=ours.window
    )
    assert theirs.figures.T_avg == pytest.approx(sampled.T_avg, rel=2e-3)
    assert theirs.figures.I_cu == pytest.approx(sampled.I_cu, rel=2e-3)
    assert theirs.figures.K_pk == pytest.approx(sampled.K_pk, abs=1.0)
