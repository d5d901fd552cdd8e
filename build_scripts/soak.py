#!/usr/bin/env python3
"""The long run (make soak): plant and controller in closed loop for 60 s simulated (600,000
steps of 100 us, the default scenario: DPTC, 400 rpm, 5 N.m, free speed, carrier PWM) by the C
driver tests/c/soak.c, then valgrind memcheck over a shorter run.

Checks and prints: the time grid (each FMU's clock against (k+1) h at every step, in ulps), the
energy balance E_in - E_cu - E_mech - W_field against E_in at 1 s and at the end (bound: 0.5 %
of E_in, the bound of the 1 s test tests/test_plant_physics.py::test_energy_balance_closes), the
resident set size sampled every simulated second (flat: it may not grow by more than 1 MiB after
the first second), and valgrind's error summary. Exit status 1 if any check fails.

    python build_scripts/soak.py                      60 s, then valgrind over 0.2 s
    python build_scripts/soak.py --seconds 2 --valgrind-steps 500
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "build_scripts"))

ENERGY_BOUND = 0.005  # of E_in, as at 1 s
RSS_GROWTH_KB = 1024
H = 1e-4


@dataclass
class Sample:
    k: int
    t: float
    drift_plant: float
    drift_ctrl: float
    E_in: float
    E_cu: float
    E_mech: float
    W_field: float
    omega: float
    rss_kb: int

    @property
    def residual(self) -> float:
        return (self.E_in - self.E_cu - self.E_mech - self.W_field) / self.E_in


def command(driver: Path, steps: int, sample: int) -> list[str]:
    from c_drivers import library_args
    from srm_cosim.drive.scenario import Scenario
    from srm_cosim.locations import fmu_path

    plant_args, p = library_args(fmu_path("SRMPlant"))
    ctrl_args, c = library_args(fmu_path("DPTCController"))
    names_p = ["duty[1]", "duty[2]", "duty[3]", "i[1]", "i[2]", "i[3]", "theta", "omega"]
    names_p += ["E_in", "E_cu", "E_mech", "W_field"]
    names_c = ["i[1]", "i[2]", "i[3]", "theta", "omega", "duty[1]", "duty[2]", "duty[3]"]
    vrs = ",".join(str(p[n]) for n in names_p) + "," + ",".join(str(c[n]) for n in names_c)
    scenario = Scenario()
    omega = scenario.speed.initial() * 2 * 3.141592653589793 / 60
    settings = [f"p{'i' if isinstance(v, int) else 'r'}{p[n]}={v}" for n, v in scenario.plant_parameters().items()]
    settings += [
        f"c{'i' if isinstance(v, int) else 'r'}{c[n]}={v}" for n, v in scenario.controller_parameters().items()
    ]
    settings += [f"pr{p['T_load']}={scenario.load.initial()}", f"pr{p['omega_set']}={omega}"]
    settings += [f"cr{c['omega_ref']}={omega}", f"cr{c['T_ref_in']}=0"]
    return [str(driver), *plant_args, *ctrl_args, str(steps), repr(H), str(sample), vrs, *settings]


def parse(out: str) -> list[Sample]:
    rows = []
    for line in out.splitlines():
        f = line.split()
        rows.append(Sample(int(f[0]), *map(float, f[1:9]), int(f[9])))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated time of the long run (default 60)")
    parser.add_argument("--valgrind-steps", type=int, default=2000, help="steps under valgrind (default 2000; 0: none)")
    args = parser.parse_args(argv)
    from c_drivers import compile_driver

    work = Path(tempfile.mkdtemp(prefix="srm_soak_"))
    failures: list[str] = []
    try:
        driver = compile_driver("soak", work / "soak")
        steps = int(round(args.seconds / H))
        sample = min(10000, steps)
        result = subprocess.run(command(driver, steps, sample), capture_output=True, text=True)
        if result.returncode != 0:
            print(result.stderr[-2000:])
            return 1
        rows = parse(result.stdout)
        first, last = rows[0], rows[-1]
        drift = max(last.drift_plant, last.drift_ctrl)
        growth = max(r.rss_kb for r in rows) - first.rss_kb
        print(
            f"soak: {last.k} steps, {last.t:.6g} s simulated; omega {first.omega:.4f} rad/s at {first.t:g} s, "
            f"{last.omega:.4f} rad/s at the end"
        )
        print(
            f"soak: time grid: each FMU's clock is within {last.drift_plant:g} ulp (plant) and {last.drift_ctrl:g} "
            f"ulp (controller) of (k+1) h at every step, k up to {last.k}"
        )
        print(
            f"soak: energy balance: residual {first.residual * 100:.4f} % of E_in ({first.E_in:.4f} J) at "
            f"{first.t:g} s, {last.residual * 100:.4f} % of E_in ({last.E_in:.2f} J) at {last.t:g} s "
            f"(bound {ENERGY_BOUND * 100:g} %)"
        )
        print(
            f"soak: resident set size {first.rss_kb} kB at {first.t:g} s, at most {first.rss_kb + growth} kB after "
            f"({growth:+d} kB; samples every {sample} steps: {', '.join(str(r.rss_kb) for r in rows[:3])}, ...)"
        )
        if drift > 1.0:
            failures.append(f"the time grid drifted by {drift:g} ulp")
        for r in (first, last):
            if not abs(r.residual) < ENERGY_BOUND:
                failures.append(f"energy residual {r.residual * 100:.4f} % at {r.t:g} s")
        if growth > RSS_GROWTH_KB:
            failures.append(f"memory grew by {growth} kB")
        if args.valgrind_steps:
            if not shutil.which("valgrind"):
                print("soak: valgrind skipped: not installed (Debian: apt-get install valgrind)")
            else:
                cmd = ["valgrind", "--tool=memcheck", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect"]
                cmd += ["--error-exitcode=3", *command(driver, args.valgrind_steps, args.valgrind_steps)]
                vg = subprocess.run(cmd, capture_output=True, text=True)
                summary = re.findall(r"ERROR SUMMARY: .*", vg.stderr)
                leaks = re.findall(r"(definitely lost: .*|All heap blocks were freed.*)", vg.stderr)
                print(
                    f"soak: valgrind memcheck over {args.valgrind_steps} steps: {summary[-1] if summary else '?'}; "
                    f"{leaks[-1] if leaks else ''}"
                )
                if vg.returncode != 0:
                    failures.append(f"valgrind exit status {vg.returncode}")
                    print(vg.stderr[-3000:])
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for failure in failures:
        print(f"soak: FAILED: {failure}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
