"""The fuzz targets of tests/fuzz/ in `make test`: the regression corpus (the seeds and every
input a fuzzer found, each a fixed bug) replayed through the machine-data loader and the
FMU-state deserializer built with gcc and ASan+UBSan, then a short deterministic libFuzzer run
from it when clang's libFuzzer is installed. The long runs are `make fuzz` (build_scripts/fuzz.py)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "build_scripts"))
import fuzz  # noqa: E402

pytestmark = pytest.mark.robustness


@pytest.mark.parametrize("target", fuzz.TARGETS)
def test_the_regression_corpus_replays_clean_under_asan_and_ubsan(target, tmp_path, plant_fmu, controller_fmu):
    inputs = sorted((fuzz.REGRESSION / target).iterdir())
    assert inputs, f"no regression inputs for {target}"
    binary = fuzz.build_replay(target, tmp_path)
    result = subprocess.run(
        [str(binary), *map(str, inputs)], capture_output=True, text=True, env=fuzz.resources_env(target), timeout=300
    )
    assert result.returncode == 0, result.stdout + result.stderr[-3000:]
    assert f"replayed {len(inputs)} inputs" in result.stdout
    assert "runtime error" not in result.stderr and "AddressSanitizer" not in result.stderr, result.stderr[-3000:]


@pytest.mark.parametrize("target", fuzz.TARGETS)
def test_a_short_libfuzzer_run_from_the_regression_corpus_finds_nothing(target, tmp_path, plant_fmu, controller_fmu):
    clang = fuzz.clang()
    if clang is None:
        pytest.skip("clang with libFuzzer is not installed (make fuzz installs clang-14 libclang-rt-14-dev as root)")
    binary = fuzz.build(target, [clang], ["-fsanitize=fuzzer", *fuzz.SANITIZE], tmp_path / target)
    corpus = tmp_path / "corpus"
    shutil.copytree(fuzz.REGRESSION / target, corpus)
    result = subprocess.run(
        [
            str(binary),
            "-runs=3000",
            "-seed=1",
            f"-max_len={fuzz.MAX_LEN}",
            "-timeout=10",
            f"-artifact_prefix={tmp_path}/",
        ]
        + [str(corpus)],
        capture_output=True,
        text=True,
        env=fuzz.resources_env(target),
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Done 3000 runs" in result.stderr
