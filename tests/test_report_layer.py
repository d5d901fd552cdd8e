"""Only srm_cosim.report imports matplotlib (issue 19): importing any module below it imports no
matplotlib, and the report modules of the table, the study and a drive run draw on
matplotlib.figure.Figure, so importing them loads no pyplot and chooses no backend."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import srm_cosim

ABOVE = ("srm_cosim.report", "srm_cosim.cli")
FIGURE_ONLY = (
    "srm_cosim.report.drive",
    "srm_cosim.report.run",
    "srm_cosim.report.table",
    "srm_cosim.report.study_figures",
    "srm_cosim.report.study_findings",
    "srm_cosim.report.study_markdown",
)


def _modules_below_report() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages(srm_cosim.__path__, "srm_cosim.")]
    return sorted(n for n in names if not n.startswith(ABOVE) and not n.endswith("__main__"))


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_no_module_below_report_imports_matplotlib() -> None:
    modules = _modules_below_report()
    assert "srm_cosim.paper.table" in modules and "srm_cosim.paper.study_run" in modules
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module(name)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))\n"
    )
    proc = _run(code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_the_report_modules_choose_no_backend() -> None:
    code = (
        "import importlib, sys\n"
        "import matplotlib\n"
        "calls = []\n"
        "matplotlib.use = lambda *args, **kwargs: calls.append(args)\n"
        f"for name in {FIGURE_ONLY!r}:\n"
        "    importlib.import_module(name)\n"
        "print('matplotlib.pyplot' in sys.modules, calls)\n"
    )
    proc = _run(code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False []"
