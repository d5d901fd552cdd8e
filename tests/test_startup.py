"""What a `srm-cosim run` process loads (issue 20, item 5): no tqdm for a run that shows no bar,
no importlib.resources for the old paths' finder; the bar itself still comes when asked for."""

from __future__ import annotations

import os
import subprocess
import sys

from srm_cosim.drive.progress import LONG_RUN_STEPS, step_bar
from srm_cosim.locations import PACKAGE


def test_a_run_without_a_bar_loads_no_tqdm(tmp_path):
    code = (
        "import sys\n"
        "from srm_cosim.cli.app import main\n"
        f"assert main(['run', '--stop-time', '0.01', '--no-plot', '--output', {str(tmp_path)!r}]) == 0\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'tqdm' or m == 'importlib.resources'))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(PACKAGE.parent), "SRM_COSIM_CACHE": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_the_bar_is_tqdm_when_shown_and_nothing_otherwise():
    from tqdm import tqdm

    shown = step_bar(True)(10)
    try:
        assert isinstance(shown, tqdm)
    finally:
        shown.close()
    for hidden in (step_bar(False)(LONG_RUN_STEPS), step_bar(None)(LONG_RUN_STEPS - 1)):
        assert not isinstance(hidden, tqdm)
        hidden.update(5)
        hidden.close()
    long_run = step_bar(None)(LONG_RUN_STEPS)
    try:
        assert isinstance(long_run, tqdm)
    finally:
        long_run.close()
