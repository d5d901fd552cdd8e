"""Shared fixtures: the FMUs under test (dist/ or the folder SRM_COSIM_FMU_DIR names, e.g. the
sanitizer build), their machine data, and a factory of FMU instances freed at teardown."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from srm_cosim.fmi.fmu import Fmu, unpacked
from srm_cosim.locations import fmu_path, test_fmu_path
from srm_cosim.machine.geometry import Geometry

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))  # the tests' own helper modules
sys.path.insert(1, str(ROOT / "docs" / "examples"))  # plant_demo, the plant's stand-alone example
sys.path.insert(2, str(ROOT))  # benchmarks/, the cost figures of `make bench` (not in the wheel)

OpenFmu = Callable[..., Fmu]


def built(path: Path) -> Path:
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `make fmus` (or `make test`) first")
    return path


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    return built(fmu_path("SRMPlant"))


@pytest.fixture(scope="session")
def controller_fmu() -> Path:
    return built(fmu_path("DPTCController"))


@pytest.fixture(scope="session")
def probe_fmu() -> Path:
    return built(test_fmu_path("Probe"))


@pytest.fixture(scope="session")
def hysteresis_fmu() -> Path:
    return built(test_fmu_path("HysteresisController"))


@pytest.fixture(scope="session")
def angle_probe_fmu() -> Path:
    return built(test_fmu_path("AngleProbe"))


@pytest.fixture(scope="session")
def plant_dir(plant_fmu: Path) -> str:
    return unpacked(plant_fmu)


@pytest.fixture(scope="session")
def plant_machine_data(plant_dir: str) -> Any:
    from srm_cosim.machine.data import load

    return load(Path(plant_dir) / "resources" / "machine_data.txt")


@pytest.fixture(scope="session")
def controller_tables(controller_fmu: Path) -> Any:
    """The controller's own (coarse) machine tables, as shipped in its resources."""
    from srm_cosim.machine.data import load

    return load(Path(unpacked(controller_fmu)) / "resources" / "machine_data.txt")


def geometry_of(fmu: Path) -> Geometry:
    geometry = Geometry.of_fmu(fmu)
    if geometry is None:
        raise FileNotFoundError(f"{fmu} ships no resources/machine_data.txt")
    return geometry


@pytest.fixture(scope="session")
def plant_geometry(plant_fmu: Path) -> Geometry:
    """Phases, rotor poles, electrical period, stroke and half pitch of the plant's machine."""
    return geometry_of(plant_fmu)


@pytest.fixture(scope="session")
def controller_geometry(controller_fmu: Path) -> Geometry:
    """The geometry of the controller's own machine tables."""
    return geometry_of(controller_fmu)


@pytest.fixture
def open_fmu() -> Iterator[OpenFmu]:
    """open_fmu(fmu, parameters=None, *, initialize=True, start_time=0.0, **options) -> Fmu.

    fmu: a model name of ours ("SRMPlant"), or a path. options go to Fmu (instance_name,
    logging_on, unzipdir, guid). Instances are logged on by default, so a failing test shows
    what the FMU said, and every instance is freed at teardown, also when the test fails."""
    opened: list[Fmu] = []

    def factory(
        fmu: str | Path,
        parameters: dict[str, Any] | None = None,
        *,
        initialize: bool = True,
        start_time: float = 0.0,
        **options: Any,
    ) -> Fmu:
        path = built(fmu_path(fmu)) if isinstance(fmu, str) else Path(fmu)
        options.setdefault("logging_on", True)
        instance = Fmu(path, **options)
        opened.append(instance)
        if initialize:
            instance.initialize(parameters or {}, start_time=start_time)
        return instance

    yield factory
    for instance in reversed(opened):
        instance.close()
