"""Drives SRMPlant alone at a held speed with a plain current-hysteresis law at fixed angles,
sampled at 10 kHz with the one-period delay of a real drive: the plant's stand-alone demo.

    python docs/examples/plant_demo.py --speed 400 --current 6 --output results
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from srm_cosim.cosim.results import Recorder, write_csv
from srm_cosim.drive.metrics import figures_of_merit, steady_window
from srm_cosim.drive.operating_point import plant_geometry
from srm_cosim.fmi.fmu import Fmu, FmuCallError
from srm_cosim.locations import fmu_path
from srm_cosim.machine.geometry import Geometry, plot_window
from srm_cosim.machine.speed import rpm_to_rad_per_s
from srm_cosim.report.drive import plot_drive

RECORDED = [
    "i[1]",
    "i[2]",
    "i[3]",
    "psi[1]",
    "psi[2]",
    "psi[3]",
    "T_phase[1]",
    "T_phase[2]",
    "T_phase[3]",
    "T_e",
    "T_e_mean",
    "T_e_min",
    "T_e_max",
    "T_e_sq_mean",
    "i_sq_mean",
    "theta",
    "omega",
    "P_cu",
    "E_in",
    "E_cu",
    "E_mech",
    "W_field",
]
THETA_ON, THETA_OFF = math.radians(2.0), math.radians(17.0)  # conduction interval of each phase [rad]


def hysteresis_duty(
    theta: float,
    currents: np.ndarray,
    previous: np.ndarray,
    geometry: Geometry,
    *,
    i_ref: float,
    band: float,
    theta_on: float,
    theta_off: float,
) -> np.ndarray:
    """+1 below i_ref - band, 0 above i_ref + band, inside [theta_on, theta_off); -1 outside."""
    duty = np.empty(geometry.phases)
    for p in range(geometry.phases):
        x = (theta - p * geometry.stroke) % geometry.electrical_period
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


def run(plant_path: Path, speed_rpm: float, i_ref: float, stop_time: float, h: float = 1e-4) -> dict[str, np.ndarray]:
    with Fmu(plant_path, "plant") as plant:
        geometry = plant_geometry(plant_path)
        plant.initialize({"speed_mode": 1, "omega_set": rpm_to_rad_per_s(speed_rpm), "pwm_mode": 1})
        outputs = plant.real_buffer(RECORDED)
        duty_in = plant.real_buffer([f"duty[{p + 1}]" for p in range(geometry.phases)])
        recorder = Recorder(RECORDED, capacity=int(stop_time / h) + 1)
        applied = np.full(geometry.phases, -1.0)  # the duty being applied during this period
        theta = RECORDED.index("theta")
        n = int(round(stop_time / h))
        plant.read(outputs)
        for k in range(n):
            values = outputs.values
            # computed from samples at t_k, applied from t_{k+1}: the computation delay
            planned = hysteresis_duty(
                values[theta],
                values[0:3],
                applied,
                geometry,
                i_ref=i_ref,
                band=0.2,
                theta_on=THETA_ON,
                theta_off=THETA_OFF,
            )
            duty_in.values[:] = applied
            plant.write(duty_in)
            plant.do_step(h, k * h)
            applied = planned
            plant.read(outputs)
            recorder.append((k + 1) * h, outputs.values)
        return recorder.signals()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plant", type=Path, default=fmu_path("SRMPlant"))
    parser.add_argument("--speed", type=float, default=400.0, help="held speed [rpm]")
    parser.add_argument("--current", type=float, default=6.0, help="current reference [A]")
    parser.add_argument("--stop-time", type=float, default=0.2, help="[s]")
    parser.add_argument("--output", type=Path, default=Path("results"))
    args = parser.parse_args(argv)
    try:
        signals = run(args.plant, args.speed, args.current, args.stop_time)
        period = plant_geometry(args.plant).electrical_period
    except (FmuCallError, FileNotFoundError, ValueError) as exc:
        print(f"plant_demo: {exc}", file=sys.stderr)
        return 1
    fig = figures_of_merit(signals, period, omega_ref=rpm_to_rad_per_s(args.speed))
    E_in, E_cu, E_mech, W = (signals[n][-1] for n in ("E_in", "E_cu", "E_mech", "W_field"))
    print(
        f"SRMPlant at {args.speed:g} rpm (held), current hysteresis {args.current:g} A, "
        f"{math.degrees(THETA_ON):g}..{math.degrees(THETA_OFF):g} deg, carrier PWM"
    )
    print(
        f"  T_avg {fig.T_avg:.3f} N.m   K_pk {fig.K_pk:.1f} %   K_rms {fig.K_rms:.1f} %   "
        f"I_cu {fig.I_cu:.3f} A   peak current {fig.i_peak:.2f} A   ({fig.periods} electrical periods)"
    )
    print(
        f"  energy: E_in {E_in:.3f} J = E_cu {E_cu:.3f} + E_mech {E_mech:.3f} + W_field {W:.4f} "
        f"(residual {(E_in - E_cu - E_mech - W) / E_in * 100:+.4f} %)"
    )
    csv_path = write_csv(args.output / "plant_demo.csv", signals)
    window = plot_window(signals["theta"], steady_window(signals["theta"], period), period, periods=4)
    png = plot_drive(
        signals,
        args.output / "plant_demo.png",
        window=window,
        title=f"SRMPlant, held {args.speed:g} rpm, current hysteresis {args.current:g} A",
    )
    print(f"  wrote {csv_path} and {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
