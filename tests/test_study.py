"""`srm-cosim study` in its reduced form (Plan.quick: 200 rpm, coarse grids, ~45 runs): the study
checks its own claims on this run's numbers, and writes its report and figures.
- the mean-torque copper-loss bound is below every method's I_cu (it is a true lower bound: any
  drive with that mean torque is above it, whatever its ripple);
- the constant-torque bound is independently right where the answer is known: with one phase
  alone it is that phase's current for the torque; and it is above the mean-torque bound;
- every angle the search found is no worse than its neighbours at +-0.25 deg;
- the symmetric reading's I_cu varies with theta_on (0..2 deg) by less than the spec reading's."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from srm_cosim.machine.data import lookup
from srm_cosim.paper.bound import copper_bound, min_copper_at, operating_torque
from srm_cosim.paper.study import DEG, StudyConfig
from srm_cosim.paper.study_run import Plan, run_study
from srm_cosim.report.study_figures import write_figures
from srm_cosim.report.study_markdown import write_report


@pytest.fixture(scope="module")
def quick_study(plant_fmu, controller_fmu, tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    config = StudyConfig(plant=plant_fmu, controller=controller_fmu)
    res = run_study(config, Plan.quick(), folder / "results", progress=False)
    figures = write_figures(res, folder / "img")
    write_report(res, folder / "study.md", folder / "results", folder / "img")
    return res, folder, figures


def test_the_bound_is_below_every_method(quick_study):
    res, _, _ = quick_study
    assert res.bound_below_every_method() == []
    rows = [*res.protocol, *res.sweep, *(s.row for s in res.searches)]
    assert len(rows) > 10
    for r in rows:  # and the constant-torque bound is above the mean-torque one
        assert res.bounds[r["speed_rpm"]]["I_cu"] > res.bounds_mean[r["speed_rpm"]]["I_cu"]


def test_a_search_only_takes_runs_that_hold_their_operating_point(quick_study):
    """A run whose speed loop lost the speed or whose torque is not load + friction makes less
    torque than asked and can have any copper loss: the searches score it +inf, so a found best
    always holds its operating point (on the FEA machine some angles do not)."""
    from srm_cosim.drive.operating_point import LOAD
    from srm_cosim.paper.search import holds_operating_point, score

    res, _, _ = quick_study
    assert res.searches and all(holds_operating_point(s.row) for s in res.searches)
    T = operating_torque(200.0)
    held = {"speed_rpm": 200.0, "T_avg": T * 1.005, "speed_error_rpm": -1.5, "I_cu": 5.2}
    assert holds_operating_point(held) and score(held, "I_cu") == 5.2
    for off in ({"T_avg": T * 0.98}, {"speed_error_rpm": 2.5}):
        row = {**held, **off}
        assert not holds_operating_point(row, LOAD) and score(row, "I_cu") == math.inf


def test_the_found_best_angle_is_no_worse_than_its_neighbours(quick_study):
    res, _, _ = quick_study
    assert res.neighbour_checks and all(len(nb) >= 1 for _, nb in res.neighbour_checks)
    assert res.best_not_worse_than_neighbours() == []
    for sr, _ in res.neighbour_checks:  # the search found a point at least as good as its whole grid
        assert sr.row["I_cu"] <= min(v for _, v in sr.grid) + 1e-12


def test_the_symmetric_reading_depends_less_on_theta_on(quick_study):
    res, _, _ = quick_study
    sp = res.theta_on_spreads(200.0)
    print(f"\nI_cu range over theta_on 0..2 deg at 200 rpm: {sp}")
    assert sp["DPTC-sym"] < sp["DPTC"]


def test_the_report_and_figures_are_written(quick_study):
    res, folder, figures = quick_study
    text = (folder / "study.md").read_text()
    assert "## The static copper-loss bound" in text and "## The study's own checks" in text
    assert "NO:" not in text
    assert figures and all(path.parent == folder / "img" for path in figures)
    for path in figures:
        assert path.is_file() and path.stat().st_size > 1000
    assert sorted((folder / "results").glob("*.png")) == []  # the figures go where they were asked for


def test_the_report_links_every_figure_where_it_was_written(quick_study):
    """Every image the report links is a figure written for it (relative to the report), and
    every figure written is linked: docs/study.md shows the figures `make study` commits."""
    _, folder, figures = quick_study
    text = (folder / "study.md").read_text()
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", text)
    assert links and sorted((folder / link).resolve() for link in links) == sorted(p.resolve() for p in figures)
    assert all(link.startswith("img/") for link in links)
    assert "CSVs: `" in text and f"figures: `{folder / 'img'}`" in text


def test_the_bound_with_one_phase_is_that_phases_current(plant_machine_data):
    """At an angle where only one phase is motoring there is nothing to share: the bound's sum i^2
    is the square of the current that makes T there, which this test finds by bisection on the
    plant's torque table (independent of the bound's interpolation)."""
    md = plant_machine_data
    T = operating_torque(200.0)
    for theta in (10.0 * DEG, 12.0 * DEG):  # phase 1 at 10-12 deg; phase 2 generating, 3 generating
        xs = [((theta - p * md.stroke) % (2 * md.half_pitch)) for p in range(3)]
        assert sum(0 < x < md.half_pitch for x in xs) == 1
        isq, _ = min_copper_at(md, theta, T)
        lo, hi = 0.0, float(md.axis("psi")[-1])
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if lookup(md, "T_xpsi", xs[0], mid) < T else (lo, mid)
        i = float(lookup(md, "i_xpsi", xs[0], 0.5 * (lo + hi)))
        assert math.sqrt(isq) == pytest.approx(i, rel=1e-6)


def test_the_shared_bound_is_below_any_fixed_sharing(plant_machine_data):
    """The bound's sharing at each angle is no worse than fixed rules (all on the incoming phase,
    a linear ramp), evaluated independently on the same tables."""
    md = plant_machine_data
    T = operating_torque(400.0)
    bound = copper_bound(md, T, n_theta=60)
    assert bound["i_sq"].shape == (60,)
    for theta, isq in zip(bound["theta"], bound["i_sq"]):
        for frac in (0.0, 0.25, 0.5, 0.75, 1.0):
            other, _ = _fixed_sharing(md, float(theta), T, frac)
            assert isq <= other + 1e-9


def _fixed_sharing(md, theta, T, frac):
    xs = [((theta - p * md.stroke) % (2 * md.half_pitch)) for p in range(3)]
    motoring = [p for p, x in enumerate(xs) if 0 < x < md.half_pitch]
    shares = [frac * T, (1 - frac) * T] if len(motoring) == 2 else [T]
    total = 0.0
    for p, t in zip(motoring, shares):
        psi = np.linspace(0, md.axis("psi")[-1], 20001)
        Tp = lookup(md, "T_xpsi", xs[p], psi)
        k = int(np.searchsorted(np.maximum.accumulate(Tp), t))
        if k >= len(psi):
            return math.inf, None
        total += float(lookup(md, "i_xpsi", xs[p], psi[k])) ** 2
    return total, None


def test_at_800_rpm_the_voltage_limit_not_the_switch_makes_dptc_equal_pwm_ditc(plant_fmu, controller_fmu):
    """docs/comparison.md's attribution, measured: with the speed-limit switch off DPTC at 800 rpm
    (default theta_on = 2 deg) still equals PWM-DITC and has no negative torque, and the cause is
    the voltage limit: demagnetising the outgoing phase takes more rotation than is left."""
    from srm_cosim.paper.bound import demagnetisation_angle
    from srm_cosim.paper.study import StudyPoint, row_of, run_point

    config = StudyConfig(plant=plant_fmu, controller=controller_fmu)
    pwm = row_of(p := StudyPoint.of("PWM-DITC", 800.0), run_point(p, config))
    off = row_of(q := StudyPoint.of("DPTC", 800.0, speed_limit=0), run_point(q, config))
    print(
        f"\n800 rpm: PWM-DITC I_cu {pwm['I_cu']:.4f} A, DPTC switch off {off['I_cu']:.4f} A, T_e min {off['T_min']:.2f}"
    )
    assert off["fallback_share"] == 0.0  # the switch was really off
    assert abs(off["I_cu"] - pwm["I_cu"]) < 0.005 * pwm["I_cu"]
    assert off["T_min"] > 0.0
    d = demagnetisation_angle(config, 800.0, 2 * DEG)
    assert d["demag_deg"] > d["left_deg"]


def test_study_command_names_a_missing_machine_data_file(tmp_path):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "study", "--quick", "--controller-machine", str(tmp_path / "none.txt")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"srm-cosim: --controller-machine {tmp_path / 'none.txt'}: no such machine-data file"
    ]


@pytest.mark.slow
def test_a_figures_folder_that_is_a_file_is_refused_before_the_runs(tmp_path):
    import subprocess
    import sys

    taken = tmp_path / "taken"
    taken.write_text("")
    proc = subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "study", "--quick", "--figures", str(taken), "--output", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"srm-cosim: --figures {taken}: is a file, expected a folder for the results"
    ]
    assert proc.stdout == ""  # nothing ran


def test_the_study_rows_on_a_local_cluster_equal_the_serial_ones(plant_fmu, controller_fmu):
    """evaluate on the sweep's engine (two worker processes) gives the serial rows bit for bit,
    so the study's searches can run on a cluster without changing a figure."""
    from distributed import Client, LocalCluster

    from srm_cosim.paper.study import StudyPoint, evaluate
    from srm_cosim.sweep.engine import Engine

    config = StudyConfig(plant_fmu, controller_fmu, stop_periods=8)
    points = [StudyPoint.of("PWM-DITC", 200.0, theta_on=0.0), StudyPoint.of("DPTC-sym", 400.0, theta_on=1.0 * DEG)]
    serial = evaluate(points, config)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client, Engine(client=client, progress=False) as engine:
            remote = evaluate(points, config, engine=engine)
    assert len(remote) == len(serial) == 2
    for a, b in zip(serial, remote):
        assert a.keys() == b.keys()
        for key in a:
            assert a[key] == b[key] or (a[key] != a[key] and b[key] != b[key]), key


def test_study_machine_option_sets_both_fmus_and_refuses_a_second_source(tmp_path):
    """--machine fea gives both FMUs their FEA tables and the machine's R (as `table --machine`
    does); with --plant-machine as well it is a one-line error."""
    import subprocess
    import sys

    from srm_cosim.machine.catalogue import resolve
    from srm_cosim.paper.study import StudyPoint, overrides_of

    m = resolve("fea")
    config = StudyConfig(
        plant_machine=m.plant_data, controller_machine=m.controller_data, machine_parameters=tuple(m.parameters.items())
    )
    o = overrides_of(StudyPoint.of("DPTC", 400.0, theta_on=0.0), config)
    assert o["plant"]["machine_data"] == str(m.plant_data) and o["controller"]["machine_data"] == str(m.controller_data)
    assert o["plant"]["R"] == o["controller"]["R"] == m.parameters["R"] != 0.9
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "srm_cosim.cli",
            "study",
            "--quick",
            "--machine",
            "fea",
            "--plant-machine",
            str(m.plant_data),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0
    assert "--machine: sets both FMUs' machine data" in proc.stderr


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--workers", "0"], "--workers"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers: a local cluster"),
    ],
)
def test_study_engine_options_refuse_bad_values_in_one_line(args, says):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "study", "--quick", *args], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and says in proc.stderr and "Traceback" not in proc.stderr


# ---------------------------------------------------------------------------------- on a test bench
def test_the_bench_effects_take_the_preset_apart_and_scale_as_said():
    from srm_cosim.drive.presets import BENCH
    from srm_cosim.paper.nonideal import EFFECTS, covers_the_preset

    assert covers_the_preset()
    for effect in EFFECTS:  # at factor 1 each effect is its part of the preset, value for value
        plant, controller = effect.settings(1.0)
        assert plant == {n: BENCH.plant[n].value for n in effect.plant}
        assert controller == {n: BENCH.controller[n].value for n in effect.controller}
    by = {e.label: e for e in EFFECTS}
    assert by["encoder"].settings(4.0)[1]["encoder_counts"] == 2500
    assert by["noise, ADC"].settings(2.0)[1]["adc_bits"] == 11  # the LSB doubles
    assert by["sensor bandwidth"].settings(2.0)[0]["f_sense"] == 10e3
    assert by["sensor gain, offset"].settings(2.0)[1]["i_gain"] == pytest.approx(1.02)


def test_the_bench_part_measures_each_effect_against_the_ideal_drive(quick_study):
    res, folder, _ = quick_study
    by = {(r["case"], r["variant"], r["speed_rpm"]): r for r in res.bench}
    for v in ("DITC", "FCS-MPTC", "PWM-DITC", "DPTC"):
        ideal, switching = by[("ideal", v, 200.0)], by[("switching energy", v, 200.0)]
        # on a stiff link the switching energy comes from the link, not from the windings: the
        # currents and torques, so every figure, are the ideal drive's, bit for bit
        for name in ("K_pk", "K_rms", "I_cu", "T_avg"):
            assert switching[name] == ideal[name], (v, name)
        assert switching["efficiency"] < ideal["efficiency"]
        # the whole preset moves the sampled methods' ripple
        assert by[("bench", v, 200.0)]["K_rms"] != ideal["K_rms"]
    text = (folder / "study.md").read_text()
    assert "## On a test bench: converter, DC link and sensor non-idealities" in text
    assert "| 200 | DPTC |" in text.split("## On a test bench")[1]
