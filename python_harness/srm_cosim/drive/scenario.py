"""What to run: the default plant + controller wiring, the operating point (speed reference and
load as constants, steps or a CSV profile), and the start at that operating point."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from srm_cosim.cosim.connections import Connection, ConnectionMap, FmuSpec
from srm_cosim.cosim.master import InputSignal
from srm_cosim.errors import UserError
from srm_cosim.fmi.fmu import FmuFileError, model_description
from srm_cosim.locations import fmu_path
from srm_cosim.machine.speed import RAD_PER_S_PER_RPM, rpm_to_rad_per_s

DEFAULT_PLANT = fmu_path("SRMPlant")
DEFAULT_CONTROLLER = fmu_path("DPTCController")
METHODS = {"ditc": 1, "fcs-mptc": 2, "pwm-ditc": 3, "dptc": 4}
METHOD_NAMES = {v: k.upper() for k, v in METHODS.items()}


class ProfileError(UserError):
    """A speed or load profile that cannot be read."""


@dataclass(frozen=True)
class Profile:
    """A signal of time: a constant, steps ("0:200,0.1:400" = value from that time on) or a CSV file
    with columns time,value (linear between rows, held beyond the ends)."""

    times: tuple[float, ...]
    values: tuple[float, ...]
    interpolate: bool = False
    source: str | None = field(default=None, compare=False)  # the CSV file it was read from

    @classmethod
    def constant(cls, value: float) -> Profile:
        return cls((0.0,), (float(value),))

    @classmethod
    def parse(cls, text: str | float, what: str) -> Profile:
        profile = cls._parse(text, what)
        if not all(math.isfinite(v) for v in (*profile.times, *profile.values)):
            raise ProfileError(f"{what}: expected finite times and values, got {text}")
        return profile

    @classmethod
    def _parse(cls, text: str | float, what: str) -> Profile:
        if isinstance(text, (int, float)):
            return cls.constant(text)
        text = str(text).strip()
        try:
            return cls.constant(float(text))
        except ValueError:
            pass
        if ":" in text and not Path(text).exists():
            times, values = [], []
            for item in text.split(","):
                try:
                    t, v = item.split(":")
                    times.append(float(t))
                    values.append(float(v))
                except ValueError:
                    raise ProfileError(f"{what}: '{item}' is not <time>:<value>") from None
            if times != sorted(times):
                raise ProfileError(f"{what}: step times must increase, got {times}")
            return cls(tuple(times), tuple(values))
        return cls.from_csv(Path(text), what)

    @classmethod
    def from_csv(cls, path: Path, what: str) -> Profile:
        if not path.is_file():
            raise ProfileError(f"{what}: '{path}' is neither a number, <time>:<value> steps, nor a CSV file")
        times, values = [], []
        with path.open(newline="") as f:
            for line, row in enumerate(csv.reader(f), start=1):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    times.append(float(row[0]))
                    values.append(float(row[1]))
                except (ValueError, IndexError):
                    if line == 1:
                        continue  # a header
                    raise ProfileError(f"{path}:{line}: expected <time>,<value>") from None
        if not times:
            raise ProfileError(f"{path}: no <time>,<value> rows")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ProfileError(f"{path}: times must strictly increase")
        return cls(tuple(times), tuple(values), interpolate=True, source=str(path))

    @property
    def is_constant(self) -> bool:
        return len(set(self.values)) == 1

    def sample(self, t: np.ndarray) -> np.ndarray:
        times, values = np.array(self.times), np.array(self.values)
        if self.interpolate:
            return np.interp(t, times, values)
        index = np.searchsorted(times, t, side="right") - 1
        return values[np.clip(index, 0, len(values) - 1)]

    def initial(self) -> float:
        return float(self.sample(np.array([0.0]))[0])

    def describe(self, unit: str) -> str:
        """The profile as a reader takes it in: "400 rpm"; steps as "300 rpm, 500 rpm from 0.1 s"
        (every value, in order: "2..3" would hide an 8 in between); a CSV by its file and range."""
        if self.is_constant:
            return f"{self.values[0]:g} {unit}"
        if self.interpolate:
            return (
                f"{min(self.values):g}..{max(self.values):g} {unit} from {self.source or 'a CSV profile'} "
                f"over {self.times[0]:g}..{self.times[-1]:g} s"
            )
        # the first value holds from the start of the run, whatever its own time (sample clips)
        steps = [f"{v:g} {unit} from {t:g} s" for t, v in zip(self.times[1:], self.values[1:])]
        return ", ".join([f"{self.values[0]:g} {unit}", *steps])

    def changes(self, starts: np.ndarray, unit: str) -> str | None:
        """What the profile does over a span of steps (starts: their start times; a step applies
        the value sampled at its start): None when it holds one value there, else the changes,
        "300 -> 500 rpm at 0.1 s", or for a CSV profile its range over the span."""
        values = self.sample(np.asarray(starts))
        if len(values) == 0 or np.all(values == values[0]):
            return None
        if self.interpolate:
            return (
                f"{values.min():g}..{values.max():g} {unit} from {self.source or 'its CSV profile'} "
                f"between {starts[0]:g} and {starts[-1]:g} s"
            )
        steps = []
        for k in np.flatnonzero(np.diff(values)) + 1:
            at = self.times[int(np.searchsorted(self.times, starts[k], side="right")) - 1]
            steps.append(f"{values[k - 1]:g} -> {values[k]:g} {unit} at {at:g} s")
        return ", ".join(steps)


def check_operating_point(speed: Profile, load: Profile) -> None:
    """The drive turns forward against a braking load: speeds and loads of a scenario are >= 0."""
    for option, profile, unit in (("--speed", speed, "rpm"), ("--load", load, "N.m")):
        low = min(profile.values)
        if low < 0:
            what = "the drive turns forward only" if option == "--speed" else "the load opposes the rotation"
            raise ProfileError(f"{option}: {what}: expected values >= 0 {unit}, got {low:g} {unit}")


@dataclass
class Scenario:
    """One run of the drive. speed in rpm, load in N.m, times in s."""

    method: int = 4
    speed: Profile = field(default_factory=lambda: Profile.constant(400.0))
    load: Profile = field(default_factory=lambda: Profile.constant(5.0))
    # None: the run length of `srm-cosim run`, set by run_drive from the machine data the FMUs ship:
    # 12 electrical periods at the initial speed, at least 0.2 s (drive.run.run_length)
    stop_time: float | None = None
    step_size: float = 1e-4
    speed_mode: str = "free"  # "free": speed loop on the mechanics; "held": dynamometer
    control_mode: str = "speed"  # "speed": PI speed loop; "torque": T_ref_in = load
    pwm: str = "carrier"
    start_at_operating_point: bool = True
    friction: float = 0.005  # the plant's B, for the integrator preload

    @property
    def length(self) -> float:
        """The stop time once it is set (run_drive sets a None one by the run-length rule)."""
        if self.stop_time is None:
            raise UserError(
                "Scenario.stop_time is not set: run_drive sets it (12 electrical periods at the initial speed, "
                "at least 0.2 s), or give Scenario(stop_time=...)"
            )
        return self.stop_time

    def controller_parameters(self) -> dict[str, Any]:
        params: dict[str, Any] = {"method": self.method, "control_mode": 0 if self.control_mode == "speed" else 1}
        if self.start_at_operating_point:
            omega = rpm_to_rad_per_s(self.speed.initial())
            params["T_ref_0"] = self.load.initial() + self.friction * omega
        return params

    def plant_parameters(self) -> dict[str, Any]:
        params: dict[str, Any] = {
            "pwm_mode": 1 if self.pwm == "carrier" else 0,
            "speed_mode": 1 if self.speed_mode == "held" else 0,
        }
        if self.start_at_operating_point:
            params["omega_0"] = rpm_to_rad_per_s(self.speed.initial())
        return params

    def inputs(self, plant: str | None = "plant", controller: str | None = "controller") -> list[InputSignal]:
        """The scenario-driven inputs, one value per step sampled at the step's start; plant and
        controller: the FMUs of those roles (None: the map has no such role, nothing for it). A
        profile that changes needs the stop time (`length`); constant ones do not."""

        def signal(profile: Profile, scale: float = 1.0) -> float | np.ndarray:
            if profile.is_constant:
                return profile.initial() * scale
            t = np.arange(int(round(self.length / self.step_size))) * self.step_size
            return profile.sample(t) * scale

        omega_ref = signal(self.speed, RAD_PER_S_PER_RPM)
        load = signal(self.load)
        signals = []
        if controller is not None:
            signals += [
                InputSignal(controller, "omega_ref", omega_ref),
                InputSignal(controller, "T_ref_in", load if self.control_mode == "torque" else 0.0),
            ]
        if plant is not None:
            signals += [
                InputSignal(plant, "omega_set", omega_ref),
                InputSignal(plant, "T_load", 0.0 if self.speed_mode == "held" else load),
            ]
        return signals


def sensed_current(plant: Path) -> str:
    """The plant output the controller's currents come from: the current sensor's `i_sense` where
    the plant has one (ours: it reads i exactly unless f_sense is set), else the current `i`."""
    try:
        names = {v.name for v in model_description(plant).modelVariables}
    except FmuFileError:  # a missing or broken FMU: the run's own checks name it
        return "i"
    return "i_sense" if all(f"i_sense[{p}]" in names for p in (1, 2, 3)) else "i"


def drive_connections(current: str = "i") -> list[Connection]:
    """The drive's wiring between the FMUs named plant and controller: the plant's `current`
    outputs (i, or i_sense) to the controller's i, angle and speed, the duties back."""
    connections = [Connection("plant", f"{current}[{p}]", "controller", f"i[{p}]") for p in (1, 2, 3)]
    connections += [
        Connection("plant", "theta", "controller", "theta"),
        Connection("plant", "omega", "controller", "omega"),
    ]
    connections += [Connection("controller", f"duty[{p}]", "plant", f"duty[{p}]") for p in (1, 2, 3)]
    return connections


def default_map(plant: Path = DEFAULT_PLANT, controller: Path = DEFAULT_CONTROLLER) -> ConnectionMap:
    """Our plant and controller: currents (as the plant's current sensor reads them, see
    sensed_current), angle and speed to the controller, duties back."""
    connections = drive_connections(sensed_current(Path(plant)))
    return ConnectionMap(
        {"plant": FmuSpec("plant", Path(plant)), "controller": FmuSpec("controller", Path(controller))},
        connections,
        coupling="jacobi",
        order=["controller", "plant"],
        step_size=1e-4,
        origin="default map",
        roles={"plant": "plant", "controller": "controller"},
    )
