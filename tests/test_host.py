"""The C host layer (fmu_src/host/fmi2_host.h) through tests/c/fmu_steps.c: the loader says which
library did not load or which fmi2 function it lacks, the item parser refuses an item of a kind
the driver does not take or a malformed one, the logger prints the FMU's message with its
instance, status and category, and the settings and outputs of the items reach the FMU."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from c_drivers import compile_driver, library_args

pytestmark = pytest.mark.robustness


@pytest.fixture(scope="module")
def fmu_steps(tmp_path_factory) -> Path:
    return compile_driver("fmu_steps", tmp_path_factory.mktemp("host") / "fmu_steps")


def steps(driver: Path, args: list[str], *items: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(driver), *args, "3", "0.5", *items], capture_output=True, text=True, timeout=60)


def test_the_items_set_and_read_the_fmu(fmu_steps, probe_fmu):
    args, refs = library_args(probe_fmu)
    result = steps(fmu_steps, args, f"r{refs['u']}=2.5", f"o{refs['y']}", f"o{refs['clock']}")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ["0.5 2.5 0.5", "1 2.5 1", "1.5 2.5 1.5"]


@pytest.mark.parametrize("item", ["x1", "r1", "r1=", "r1=2.5x", "o", "o1x", "u1=0:1", "s1=text"])
def test_an_item_the_driver_does_not_take_is_refused(fmu_steps, probe_fmu, item):
    args, _ = library_args(probe_fmu)
    result = steps(fmu_steps, args, item)
    assert result.returncode == 1
    assert result.stderr.strip() == f"cannot read {item}"


def test_a_library_that_does_not_load_is_named(fmu_steps, tmp_path):
    missing = tmp_path / "missing.so"
    result = steps(fmu_steps, [str(missing), "file:///", "{guid}"])
    assert result.returncode == 2
    assert result.stderr.startswith(f"cannot load {missing}: ")


def test_a_library_without_the_fmi2_functions_is_refused_by_name(fmu_steps):
    result = steps(fmu_steps, ["libm.so.6", "file:///", "{guid}"])
    assert result.returncode == 2
    assert result.stderr.strip() == "libm.so.6 has no fmi2GetTypesPlatform"


def test_the_logger_prints_instance_status_category_and_message(fmu_steps, probe_fmu):
    args, _ = library_args(probe_fmu)
    result = steps(fmu_steps, [args[0], args[1], "{not the GUID}"])
    assert result.returncode == 3  # instantiation failed
    assert result.stderr.startswith("[fmu_steps 3 logStatusError] fmi2Instantiate: ")
    assert "{not the GUID}" in result.stderr
