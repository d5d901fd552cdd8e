"""Shared fixtures: the FMUs under test (dist/ or the sanitizer build) and their machine data."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmu_driver import fmu_path, unpacked  # noqa: E402


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    return fmu_path("SRMPlant")


@pytest.fixture(scope="session")
def plant_dir(plant_fmu: Path) -> str:
    return unpacked(plant_fmu)


@pytest.fixture(scope="session")
def plant_machine_data(plant_dir: str):
    from srm_cosim.machine_data import load
    return load(Path(plant_dir) / "resources" / "machine_data.txt")


@pytest.fixture(scope="session")
def controller_fmu() -> Path:
    return fmu_path("DPTCController")


@pytest.fixture(scope="session")
def controller_tables(controller_fmu: Path):
    """The controller's own (coarse) machine tables, as shipped in its resources."""
    from srm_cosim.machine_data import load
    return load(Path(unpacked(controller_fmu)) / "resources" / "machine_data.txt")
