"""The paper's operating point: its load (5 N.m), one table scenario (a method at a speed), and the
plant geometry the table's run lengths come from."""

from __future__ import annotations

from pathlib import Path

from srm_cosim.drive.scenario import Profile, Scenario  # noqa: E402
from srm_cosim.machine.geometry import Geometry, GeometryError  # noqa: E402

LOAD = 5.0


def plant_geometry(plant: Path) -> Geometry:
    if not plant.is_file():
        raise FileNotFoundError(f"FMU '{plant}' does not exist")
    geometry = Geometry.of_fmu(plant)
    if geometry is None:
        raise GeometryError(
            f"--plant {plant}: the table needs a plant FMU that ships its machine data (resources/machine_data.txt)"
        )
    return geometry


def table_scenario(method: int, speed_rpm: float, stop_time: float) -> Scenario:
    """One scenario of the table: a method at a speed and the paper's load, from the operating point."""
    return Scenario(method=method, speed=Profile.constant(speed_rpm), load=Profile.constant(LOAD), stop_time=stop_time)
