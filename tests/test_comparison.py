"""`srm-cosim table` in the test suite: the paper's relations between the four methods, checked
on our machine (see docs/comparison.md for why the margins differ from the paper's), and the
table itself byte for byte against the known one (tests/data/table.csv)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from srm_cosim.machine.speed import rpm_to_rad_per_s

METHODS = ("DITC", "FCS-MPTC", "PWM-DITC", "DPTC")
SPEEDS = (200.0, 400.0, 800.0)
B = 0.005  # SRMPlant's default friction [N.m.s/rad]
KNOWN_TABLE = Path(__file__).resolve().parent / "data" / "table.csv"


@pytest.fixture(scope="module")
def table_folder(tmp_path_factory, plant_fmu, controller_fmu) -> Path:
    out = tmp_path_factory.mktemp("table")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "srm_cosim.cli",
            "table",
            "--plant",
            str(plant_fmu),
            "--controller",
            str(controller_fmu),
            "--output",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    print(proc.stdout)
    assert proc.returncode == 0, proc.stderr
    for name in ("table.md", "table.csv", "comparison_200rpm.png", "comparison_400rpm.png", "comparison_800rpm.png"):
        assert (out / name).stat().st_size > 0
    return out


@pytest.fixture(scope="module")
def table(table_folder: Path) -> dict[tuple[str, float], dict]:
    with (table_folder / "table.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert {(r["method"], float(r["speed_rpm"])) for r in rows} == {(m, s) for m in METHODS for s in SPEEDS}
    assert len(rows) == len(METHODS) * len(SPEEDS)
    return {(r["method"], float(r["speed_rpm"])): r for r in rows}


def value(table, method: str, speed: float, key: str) -> float:
    return float(table[(method, speed)][key])


@pytest.mark.parametrize("speed", SPEEDS)
def test_every_method_holds_the_load(table, speed):
    for method in METHODS:
        expected = 5.0 + B * rpm_to_rad_per_s(speed)  # load plus friction
        assert value(table, method, speed, "T_avg") == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("speed", SPEEDS)
def test_dptc_ripple_is_below_fcs_mptc_and_ditc(table, speed):
    dptc = value(table, "DPTC", speed, "K_pk")
    assert dptc < value(table, "FCS-MPTC", speed, "K_pk")
    assert dptc < value(table, "DITC", speed, "K_pk")


@pytest.mark.parametrize("speed", [200.0, 400.0])
def test_dptc_copper_loss_index_is_below_pwm_ditc(table, speed):
    assert value(table, "DPTC", speed, "I_cu") < value(table, "PWM-DITC", speed, "I_cu")


def test_speed_limit_switch_keeps_torque_positive_at_800_rpm(table):
    assert value(table, "DPTC", 800.0, "T_min") > 0.0
    assert float(table[("DPTC", 800.0)]["fallback_share"]) > 0.0


def test_the_table_is_the_known_one_byte_for_byte(table_folder):
    """The figures of the table's runs (steady window, speed error, switching, fallback) are the
    ones the harness has always computed: tests/data/table.csv was written by `srm-cosim table`
    before the run summary took its FMUs from the map's roles (branch point ff62f55). A change of
    the FMUs that moves the figures on purpose rewrites it: srm-cosim table --output DIR, then
    copy DIR/table.csv here with LF line ends. The table is written with the csv module's CRLF
    line ends, which the repository's text files may not hold: they are put back for the check."""
    known = KNOWN_TABLE.read_bytes().replace(b"\n", b"\r\n")
    assert (table_folder / "table.csv").read_bytes() == known
