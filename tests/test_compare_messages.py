"""What `srm-cosim compare` says: each failing signal once, in the table, and the signals only in
the result once, in one line (issue 22, item 8)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from srm_cosim.cosim.results import write_csv

H = 1e-4


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "srm_cosim.cli", "compare", *args], capture_output=True, text=True, timeout=120
    )


# ---------------------------------------------------------------------------------- messages (item 8)
@pytest.fixture
def run_folder(tmp_path) -> tuple[Path, Path]:
    """A reference folder of two files and a run folder whose files have more signals, one failing."""
    t = np.arange(101) * H
    ref, res = tmp_path / "ref", tmp_path / "run"
    write_csv(ref / "plant_ref.csv", {"time": t, "i_fail": np.sin(t), "theta": t})
    write_csv(ref / "controller_ref.csv", {"time": t, "duty_ok": np.cos(t)})
    write_csv(
        res / "plant.csv",
        {"time": t, "i_fail": np.sin(t) + 1e-3, "theta": t, "T_extra": t, "E_extra": t, "P_extra": t},
    )
    write_csv(res / "controller.csv", {"time": t, "duty_ok": np.cos(t), "T_ref_extra": t})
    return res, ref


def test_each_failing_signal_is_named_once(run_folder):
    res, ref = run_folder
    proc = cli(str(res), str(ref), "--no-plots")
    assert proc.returncode == 1
    lines = (proc.stdout + proc.stderr).splitlines()
    assert [line for line in lines if "i_fail" in line] == [next(line for line in lines if "FAIL" in line)]
    assert proc.stderr == ""


def test_signals_only_in_the_result_are_one_line(run_folder):
    res, ref = run_folder
    proc = cli(str(res), str(ref), "--no-plots")
    notes = [line for line in proc.stdout.splitlines() if line.startswith("note:")]
    assert len(notes) == 1, notes
    for name in ("T_extra", "E_extra", "P_extra", "T_ref_extra"):
        assert len(re.findall(re.escape(name), proc.stdout)) == 1, name
    assert "4 signals only in the result, not compared" in notes[0]
