"""The comparison engine against known answers: patterns, options files, strict and tube verdicts
on synthetic signals with a known defect, the reports (table, JUnit, PNG), and the command's
exit codes and messages."""

from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.cosim.results import write_csv
from srm_cosim.report.traces import plot_failures
from srm_cosim.traces.compare import (
    CompareInputError,
    Options,
    compare_paths,
    compare_traces,
    matches,
    read_options,
    read_trace,
    write_options,
)
from srm_cosim.traces.formats import format_table, write_junit

H = 1e-4


def sine(t: np.ndarray, shift: float = 0.0) -> np.ndarray:
    """5 sin(2 pi 50 t), delayed by `shift` (zero until then, as a delayed response would be)."""
    return 5.0 * np.sin(2 * np.pi * 50.0 * np.maximum(t - shift, 0.0))


def trace(t: np.ndarray, **signals: np.ndarray) -> dict[str, np.ndarray]:
    return {"time": t, **signals}


def grid(n: int = 1001) -> np.ndarray:
    return np.arange(n) * H


def test_patterns_treat_brackets_as_literal():
    assert matches("i[*]", "i[1]") and matches("i[*]", "i[12]")
    assert not matches("i[*]", "psi[1]") and not matches("i[*]", "i")
    assert matches("T_e*", "T_e_mean") and matches("duty[?]", "duty[3]") and not matches("duty[?]", "duty[10]")
    assert matches("*", "anything")


def test_options_round_trip_and_first_matching_line_wins(tmp_path):
    options = Options(
        0.0,
        0.1,
        1e-4,
        1e-6,
        strict=[("i[1]", 1e-9, 0.0), ("i[*]", 1e-12, 1e-10)],
        tube=[("*", 2e-4, 0.01)],
        start_values={"speed_mode": 1, "omega_set": 41.8879020478639},
    )
    path = write_options(tmp_path / "X_ref.opt", options, comment="written by a test")
    again = read_options(path)
    assert again == options
    assert again.strict_for("i[1]") == (1e-9, 0.0) and again.strict_for("i[2]") == (1e-12, 1e-10)
    assert again.strict_for("theta") == (0.0, 0.0)  # no line: exact
    assert again.tube_for("theta") == (2e-4, 0.01)


@pytest.mark.parametrize(
    "line, message",
    [
        ("StopTime, soon", "StopTime must be a number, got 'soon'"),
        ("Strict, i[*], 1e-9", "expected 'StartTime|StopTime|StepSize|RelTol, <number>'"),
        ("Tube, i[*], -1, 0.1", "Tube widths must be >= 0"),
        ("Strict, i[*], nan, 0", "must be finite"),
    ],
)
def test_a_malformed_options_line_names_file_and_line(tmp_path, line, message):
    path = tmp_path / "X_ref.opt"
    path.write_text(f"StartTime, 0.0\n# a comment\n{line}\n")
    with pytest.raises(CompareInputError) as err:
        read_options(path)
    assert f"{path}:3:" in str(err.value) and message in str(err.value)


def test_strict_finds_the_one_bad_point_and_when():
    t = grid()
    reference = trace(t, y=sine(t), z=np.cos(t))
    result = trace(t, y=sine(t), z=np.cos(t))
    result["y"] = result["y"].copy()
    result["y"][370] += 1e-6  # a defect at t = 0.037 s
    options = Options(strict=[("y", 1e-9, 0.0)])
    report = compare_traces(result, reference, options, "strict")
    y, z = report.signals
    assert not y.passed and y.violations == 1 and y.first_violation == pytest.approx(0.037, abs=1e-15)
    assert y.worst_time == pytest.approx(0.037, abs=1e-15) and y.max_abs == pytest.approx(1e-6, rel=1e-6)
    assert z.passed and z.max_abs == 0.0  # no line for z: exact, and it is
    assert not report.passed
    assert compare_traces(result, reference, Options(strict=[("y", 2e-6, 0.0)]), "strict").passed


def test_strict_fails_on_nan_and_refuses_another_time_grid():
    t = grid()
    result = trace(t, y=np.where(t > 0.05, np.nan, sine(t)))
    report = compare_traces(result, trace(t, y=sine(t)), Options(strict=[("*", 1.0, 1.0)]), "strict")
    assert not report.passed and report.signals[0].first_violation == pytest.approx(0.0501, abs=1e-12)
    with pytest.raises(CompareInputError, match="strict mode needs the reference's time grid.*use --mode tube"):
        compare_traces(trace(t[::2], y=sine(t[::2])), trace(t, y=sine(t)), Options(), "strict")


def test_tube_passes_a_small_time_shift_and_fails_a_large_one():
    """A 1 kHz-sampled 50 Hz sine delayed by half a step stays inside a band one step wide;
    delayed by three steps it leaves the band by about 5 * 2 pi * 50 * 2 steps."""
    t = grid()
    reference = trace(t, y=sine(t))
    options = Options(tube=[("y", H, 1e-6)])
    assert compare_traces(trace(t, y=sine(t, 0.5 * H)), reference, options, "tube").passed
    late = compare_traces(trace(t, y=sine(t, 3 * H)), reference, options, "tube").signals[0]
    assert not late.passed
    assert late.max_abs == pytest.approx(5 * 2 * np.pi * 50 * 2 * H, rel=0.05)
    # the result may have its own (finer) grid
    fine = np.arange(5001) * H / 5
    assert compare_traces(trace(fine, y=sine(fine, 0.3 * H)), reference, options, "tube").passed


def test_tube_fails_a_result_that_stops_early():
    t = grid()
    report = compare_traces(trace(t[:600], y=sine(t[:600])), trace(t, y=sine(t)), Options(tube=[("*", H, 0.1)]), "tube")
    assert [s.name for s in report.failed] == ["time"]
    assert report.failed[0].first_violation == pytest.approx(t[599], abs=1e-15)


def test_reports_table_junit_and_figures(tmp_path):
    t = grid()
    bad = sine(t).copy()
    bad[500:] += 0.2
    report = compare_traces(
        trace(t, y=bad, z=np.cos(t)),
        trace(t, y=sine(t), z=np.cos(t)),
        Options(strict=[("*", 1e-9, 0.0)]),
        "strict",
        label="run/plant.csv",
    )
    table = format_table([report])
    assert "FAIL (501/1001)" in table and "1 of 2 signals pass; 1 fail" in table
    root = ET.parse(write_junit([report], tmp_path / "junit.xml")).getroot()
    cases = root.findall("testsuite/testcase")
    assert [c.get("name") for c in cases] == ["y", "z"]
    failure = cases[0].find("failure")
    assert failure is not None and "first out of tolerance at t = 0.05 s" in failure.get("message", "")
    assert cases[1].find("failure") is None
    figures = plot_failures([report], tmp_path / "figures")
    assert [f.name for f in figures] == ["plant_y.png"] and figures[0].stat().st_size > 10_000


def test_folders_pair_each_reference_with_its_result(tmp_path):
    t = grid(11)
    for case in ("a", "b"):
        write_csv(tmp_path / "ref" / case / "plant_ref.csv", trace(t, y=t * 2))
        write_csv(tmp_path / "res" / case / ("plant.csv" if case == "a" else "plant_out.csv"), trace(t, y=t * 2))
    reports = compare_paths(tmp_path / "res", tmp_path / "ref")
    assert [Path(r.label).parent.name for r in reports] == ["a", "b"] and all(r.passed for r in reports)
    assert read_trace(tmp_path / "ref" / "a" / "plant_ref.csv")["y"].tolist() == (t * 2).tolist()


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "compare", *args], capture_output=True, text=True, timeout=120
    )


@pytest.fixture
def files(tmp_path) -> dict[str, Path]:
    t = grid(101)
    paths = {
        "ref": tmp_path / "plant_ref.csv",
        "same": tmp_path / "same.csv",
        "bad": tmp_path / "bad.csv",
        "other": tmp_path / "other.csv",
        "later": tmp_path / "later.csv",
        "broken": tmp_path / "broken.csv",
    }
    write_csv(paths["ref"], trace(t, y=sine(t), z=t))
    write_csv(paths["same"], trace(t, y=sine(t), z=t))
    write_csv(paths["bad"], trace(t, y=sine(t) + (t > 0.005) * 1e-3, z=t))
    write_csv(paths["other"], trace(t, w=t))
    write_csv(paths["later"], trace(t + 1.0, y=sine(t), z=t))
    paths["broken"].write_text('"time","y"\n0.0,1.0\n0.0001,oops\n')
    (tmp_path / "plant_ref.opt").write_text("StartTime, 0.0\nStrict, y, 1e-9, 0\n")
    return paths


def test_cli_exit_codes_pass_and_fail(files, tmp_path):
    ok = cli(str(files["same"]), str(files["ref"]))
    assert ok.returncode == 0 and "2 of 2 signals pass" in ok.stdout, ok.stderr
    bad = cli(str(files["bad"]), str(files["ref"]), "--junit", str(tmp_path / "j.xml"))
    assert bad.returncode == 1
    assert re.search(r"bad\.csv +y +FAIL \(50/101\) .* 0\.0051 +atol 1e-09, rtol 0$", bad.stdout, re.MULTILINE)
    assert bad.stderr == ""  # the table says it, once
    assert (tmp_path / "j.xml").is_file() and (tmp_path / "compare-failures" / "bad_y.png").is_file()


@pytest.mark.parametrize(
    "case, args, message",
    [
        ("missing result", ["{tmp}/nope.csv", "{ref}"], "result '{tmp}/nope.csv' does not exist"),
        ("missing reference", ["{same}", "{tmp}/nope_ref.csv"], "reference '{tmp}/nope_ref.csv' does not exist"),
        ("no common signals", ["{other}", "{ref}"], "no signals in common with the reference"),
        ("disjoint time", ["{later}", "{ref}", "--mode", "tube"], "time ranges do not overlap"),
        ("unparsable", ["{broken}", "{ref}"], "broken.csv:3: expected numbers"),
        ("no such signals", ["{same}", "{ref}", "--signals", "psi[*]"], "--signals psi[*]: no signal"),
    ],
)
def test_cli_unusable_input_is_exit_2_with_one_line(files, tmp_path, case, args, message):
    values = {"tmp": str(tmp_path), **{k: str(v) for k, v in files.items()}}
    proc = cli(*[a.format(**values) for a in args])
    assert proc.returncode == 2, (case, proc.stdout, proc.stderr)
    assert message.format(**values) in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_a_signal_missing_from_the_result_fails():
    t = grid()
    report = compare_traces(trace(t, y=sine(t)), trace(t, y=sine(t), z=np.cos(t)), Options(), "strict")
    assert [(s.name, s.passed, s.tolerance) for s in report.signals] == [
        ("y", True, "atol 0, rtol 0"),
        ("z", False, "missing in the result"),
    ]
    assert not report.passed and "z" in format_table([report])


def test_tube_fails_a_result_sampled_too_coarsely():
    """Two samples at the ends of a sine would pass any band; the tube asks for the reference's rate."""
    t = grid()
    ends = t[[0, -1]]
    report = compare_traces(trace(ends, y=sine(ends)), trace(t, y=sine(t)), Options(tube=[("*", H, 0.1)]), "tube")
    assert [s.name for s in report.failed] == ["time"]
    assert "sampled at least as often as the reference" in report.failed[0].tolerance
    halves = t[::2]  # every second step: two reference steps apart, too coarse as well
    assert not compare_traces(
        trace(halves, y=sine(halves)), trace(t, y=sine(t)), Options(tube=[("*", H, 0.1)]), "tube"
    ).passed
