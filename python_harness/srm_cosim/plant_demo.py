"""Drives SRMPlant alone at a held speed with a plain current-hysteresis law at fixed angles,
sampled at 10 kHz with the one-period delay of a real drive: the plant's stand-alone demo.

    python -m srm_cosim.plant_demo --speed 400 --current 6 --output results
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from .fmu_slave import FmuCallError, FmuSlave
from .metrics import figures_of_merit, steady_window
from .plots import plot_drive
from .results import Recorder, write_csv

ROOT = Path(__file__).resolve().parents[2]
RECORDED = ["i[1]", "i[2]", "i[3]", "psi[1]", "psi[2]", "psi[3]", "T_phase[1]", "T_phase[2]", "T_phase[3]",
            "T_e", "T_e_mean", "T_e_min", "T_e_max", "T_e_sq_mean", "i_sq_mean", "theta", "omega", "P_cu",
            "E_in", "E_cu", "E_mech", "W_field"]


def hysteresis_duty(theta: float, currents: np.ndarray, previous: np.ndarray, *, i_ref: float,
                    band: float, theta_on: float, theta_off: float) -> np.ndarray:
    """+1 below i_ref - band, 0 above i_ref + band, inside [theta_on, theta_off); -1 outside."""
    duty = np.empty(3)
    for p in range(3):
        x = (theta - p * math.radians(15.0)) % math.radians(45.0)
        if theta_on <= x < theta_off:
            if currents[p] < i_ref - band:
                duty[p] = 1.0
            elif currents[p] > i_ref + band:
                duty[p] = 0.0
            else:
                duty[p] = previous[p] if previous[p] >= 0 else 1.0
        else:
            duty[p] = -1.0
    return duty


def run(plant_path: Path, speed_rpm: float, i_ref: float, stop_time: float, h: float = 1e-4) -> dict:
    plant = FmuSlave(plant_path, "plant")
    omega = speed_rpm * math.pi / 30
    try:
        plant.initialize(0.0, {"speed_mode": 1, "omega_set": omega, "pwm_mode": 1})
        outputs = plant.real_buffer(RECORDED)
        duty_in = plant.real_buffer(["duty[1]", "duty[2]", "duty[3]"])
        recorder = Recorder(RECORDED, capacity=int(stop_time / h) + 1)
        applied = np.full(3, -1.0)   # the duty being applied during this period
        n = int(round(stop_time / h))
        plant.get_real(outputs)
        for k in range(n):
            t = k * h
            values = outputs.values
            # computed from samples at t_k, applied from t_{k+1}: the computation delay
            planned = hysteresis_duty(values[RECORDED.index("theta")], values[0:3], applied, i_ref=i_ref, band=0.2,
                                      theta_on=math.radians(2.0), theta_off=math.radians(17.0))
            duty_in.values[:] = applied
            plant.set_real(duty_in)
            plant.do_step(t, h)
            applied = planned
            plant.get_real(outputs)
            recorder.append((k + 1) * h, outputs.values)
        return recorder.signals()
    finally:
        plant.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plant", type=Path, default=ROOT / "dist" / "SRMPlant.fmu")
    parser.add_argument("--speed", type=float, default=400.0, help="held speed [rpm]")
    parser.add_argument("--current", type=float, default=6.0, help="current reference [A]")
    parser.add_argument("--stop-time", type=float, default=0.2, help="[s]")
    parser.add_argument("--output", type=Path, default=Path("results"))
    args = parser.parse_args(argv)
    try:
        signals = run(args.plant, args.speed, args.current, args.stop_time)
    except (FmuCallError, FileNotFoundError, ValueError) as exc:
        print(f"plant_demo: {exc}", file=sys.stderr)
        return 1
    fig = figures_of_merit(signals, omega_ref=args.speed * math.pi / 30)
    E_in, E_cu, E_mech, W = (signals[n][-1] for n in ("E_in", "E_cu", "E_mech", "W_field"))
    print(f"SRMPlant at {args.speed:g} rpm (held), current hysteresis {args.current:g} A, 2..17 deg, carrier PWM")
    print(f"  T_avg {fig.T_avg:.3f} N.m   K_pk {fig.K_pk:.1f} %   K_rms {fig.K_rms:.1f} %   "
          f"I_cu {fig.I_cu:.3f} A   peak current {fig.i_peak:.2f} A   ({fig.periods} electrical periods)")
    print(f"  energy: E_in {E_in:.3f} J = E_cu {E_cu:.3f} + E_mech {E_mech:.3f} + W_field {W:.4f} "
          f"(residual {(E_in - E_cu - E_mech - W) / E_in * 100:+.4f} %)")
    csv_path = write_csv(args.output / "plant_demo.csv", signals)
    w = steady_window(signals["theta"])
    window = slice(w.start, min(w.stop, w.start + int(0.0075 / 1e-4 * 400 / max(args.speed, 1.0)) * 4))
    png = plot_drive(signals, args.output / "plant_demo.png", window=window,
                     title=f"SRMPlant, held {args.speed:g} rpm, current hysteresis {args.current:g} A")
    print(f"  wrote {csv_path} and {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
