"""Every Python snippet of the README and docs/ runs as written, saved as a script (issue 22,
items 3 and 4): in a folder of its own that holds the checkout's dist/ and python_harness/ and a
copy of docs/, so what a snippet writes stays there. And the library's run length is the
command's: run_drive(Scenario()) and `srm-cosim run` run the same stop time and give the same
figures."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from srm_cosim.cli import main
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Profile, Scenario

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```python\n(.*?)```", re.S)


def snippets() -> list[tuple[str, str]]:
    found = []
    for doc in DOCS:
        for k, match in enumerate(BLOCK.finditer(doc.read_text())):
            found.append((f"{doc.relative_to(ROOT)}#{k + 1}", match.group(1)))
    return found


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("docs")
    for name in ("dist", "python_harness", "build"):
        (folder / name).symlink_to(ROOT / name)
    shutil.copytree(ROOT / "docs", folder / "docs")
    return folder


def test_the_docs_have_snippets():
    assert len(snippets()) >= 7


@pytest.mark.slow
@pytest.mark.parametrize(("label", "code"), snippets(), ids=[label for label, _ in snippets()])
def test_a_snippet_runs_as_written(workspace, label, code):
    script = workspace / f"snippet_{re.sub(r'[^a-z0-9]+', '_', label.lower())}.py"
    script.write_text(code)
    env = {**os.environ, "PYTHONPATH": str(ROOT / "python_harness")}
    done = subprocess.run(
        [sys.executable, str(script)], cwd=workspace, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, f"{label}:\n{done.stderr[-2000:]}"
    assert "Traceback" not in done.stderr, done.stderr[-2000:]


@pytest.mark.parametrize("rpm", [200.0, 400.0])
def test_the_librarys_run_length_is_the_commands(capsys, tmp_path, rpm):
    run = run_drive(Scenario(speed=Profile.constant(rpm)), progress=False)
    assert run.figures is not None  # 200 rpm: 0.2 s held no steady window (figures None, no message)
    assert main(["run", "--speed", f"{rpm:g}", "--no-plot", "--quiet", "--output", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"I_cu {run.figures.I_cu:.4f} A" in out and f"T_avg {run.figures.T_avg:.3f} N.m" in out, out
    period = 60.0 / (rpm * 8)  # an electrical period of the 12/8 machine
    assert run.scenario.stop_time == pytest.approx(max(0.2, 12 * period), abs=1e-12)
