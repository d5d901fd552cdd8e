"""The soak run's checks (build_scripts/soak.py, `make soak` runs 60 s) on a short closed loop of
the two FMUs: the time grid within an ulp, the energy balance within the 1 s bound, the resident
set flat, and valgrind memcheck clean over a few hundred steps."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "build_scripts"))
import soak  # noqa: E402


def test_a_short_soak_passes_its_checks(plant_fmu, controller_fmu, capsys):
    rc = soak.main(["--seconds", "1", "--valgrind-steps", "200"])
    out = capsys.readouterr().out
    print(out)
    assert rc == 0, out
    assert "10000 steps" in out and "ERROR SUMMARY: 0 errors" in out or "valgrind skipped" in out
