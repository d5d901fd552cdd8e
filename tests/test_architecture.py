"""The package's shape: its subpackages are layers (the import-linter contracts of pyproject.toml),
its module graph has no cycle, figures stay in report, every function and module is small enough
to read at once, the old module paths forward for one release, and the command's exit codes follow
the error classes (a user error is 2 by its class, anything else 3, a ValueError included)."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "python_harness" / "srm_cosim"
sys.path.insert(0, str(ROOT / "build_scripts"))
import lint_structure  # noqa: E402

# the subpackages below report, and the top-level modules under them
BELOW_REPORT = ("paper", "sweep", "interop", "traces", "drive", "cosim", "machine", "fmi", "errors", "locations")


def package_modules() -> list[str]:
    names = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__main__":
            continue
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    return grimp.build_graph("srm_cosim", cache_dir=None)


def cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """Every module that lies on an import cycle, with one cycle through it (a depth-first search
    over the imports grimp finds: module level and inside functions alike)."""
    found: list[list[str]] = []
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(module: str) -> None:
        state[module] = 1
        stack.append(module)
        for imported in sorted(graph.find_modules_directly_imported_by(module)):
            if state.get(imported) == 1:
                found.append([*stack[stack.index(imported) :], imported])
            elif imported not in state:
                visit(imported)
        stack.pop()
        state[module] = 2

    for module in sorted(graph.modules):
        if module not in state:
            visit(module)
    return found


def test_the_module_graph_has_no_cycle(graph):
    found = cycles(graph)
    assert not found, "import cycles:\n" + "\n".join(" -> ".join(c) for c in found)


def test_the_cycle_search_finds_a_cycle():
    """The search itself, on the real graph with one deliberate import added from a low layer to a
    high one (what a careless `from srm_cosim.cli import ...` in fmi would do)."""
    graph = grimp.build_graph("srm_cosim", cache_dir=None)
    graph.add_import(importer="srm_cosim.fmi.fmu", imported="srm_cosim.cli.app")
    found = cycles(graph)
    assert any("srm_cosim.fmi.fmu" in c and "srm_cosim.cli.app" in c for c in found)


LINT_IMPORTS = str(Path(sys.executable).parent / "lint-imports")  # import-linter's command, in the venv


def test_the_layers_contract_holds():
    """pyproject.toml's [tool.importlinter] contracts, as `make lint` runs them."""
    lint = subprocess.run(
        [LINT_IMPORTS, "--config", str(ROOT / "pyproject.toml"), "--no-cache"], capture_output=True, text=True, cwd=ROOT
    )
    assert lint.returncode == 0, lint.stdout + lint.stderr
    assert "Contracts: 2 kept, 0 broken." in lint.stdout


def test_the_layers_contract_catches_an_upward_import(tmp_path):
    """The same contracts on a copy of the package with one upward import added: broken."""
    copy = tmp_path / "src"
    shutil.copytree(PACKAGE, copy / "srm_cosim", ignore=shutil.ignore_patterns("__pycache__"))
    drive = copy / "srm_cosim" / "drive" / "metrics.py"
    drive.write_text(drive.read_text() + "\nfrom srm_cosim.paper import table  # noqa: E402,F401\n")
    config = tmp_path / "contracts.toml"
    config.write_text((ROOT / "pyproject.toml").read_text())
    lint = subprocess.run(
        [LINT_IMPORTS, "--config", str(config), "--no-cache"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(copy), "PATH": "/usr/bin:/bin"},
    )
    assert lint.returncode == 1, lint.stdout + lint.stderr
    assert "srm_cosim.drive is not allowed to import srm_cosim.paper" in lint.stdout


def test_no_module_below_report_imports_matplotlib():
    """Statically (any import, inside functions too) and when every such module is imported."""
    graph = grimp.build_graph("srm_cosim", include_external_packages=True, cache_dir=None)
    below = [m for m in package_modules() if m.count(".") and m.split(".")[1] in BELOW_REPORT]
    reaching = [m for m in below if graph.chain_exists(importer=m, imported="matplotlib")]
    assert not reaching, f"these reach matplotlib: {reaching}"
    code = textwrap.dedent(
        f"""
        import importlib, sys
        for name in {below!r}:
            importlib.import_module(name)
        print(sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib'))
        """
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def test_every_function_and_module_is_small():
    files = lint_structure.python_files(lint_structure.CHECKED)
    found = [p for f in files for p in lint_structure.problems(f, in_package=f.is_relative_to(PACKAGE))]
    assert not found, "\n".join(found)


def test_the_shape_check_finds_what_it_forbids(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(61))
    source = tmp_path / "shape.py"
    source.write_text(f"def long():\n{body}\n\n\ndef lazy():\n    from srm_cosim.cli import main\n" + "\n" * 440)
    found = lint_structure.problems(source, in_package=True)
    assert any("function long of 62 lines" in p for p in found)
    assert any("lazy imports 'from srm_cosim.cli import main'" in p for p in found)
    assert any("module of 506 lines" in p for p in found)


def test_the_public_api():
    import srm_cosim

    for name in srm_cosim.__all__:
        assert getattr(srm_cosim, name) is not None, name
    from srm_cosim.cosim.master import Master
    from srm_cosim.drive.run import run_drive

    assert srm_cosim.run_drive is run_drive and srm_cosim.Master is Master
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        srm_cosim.nothing  # noqa: B018


@pytest.mark.parametrize("old", ["srm_cosim.master", "srm_cosim.fmu", "srm_cosim.machines", "srm_cosim.units"])
def test_an_old_module_path_forwards_with_a_deprecation_warning(old):
    from srm_cosim._compat import MOVED

    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} is now {' and '.join(MOVED[old])}"):
        module = importlib.import_module(old)
    new = importlib.import_module(MOVED[old][0])
    public = [n for n in dir(new) if not n.startswith("_")]
    assert public and all(getattr(module, n) is getattr(new, n) for n in public)


def test_every_old_module_path_still_imports():
    from srm_cosim._compat import MOVED

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for old in MOVED:
            sys.modules.pop(old, None)
            assert importlib.import_module(old) is not None, old


def test_an_old_module_split_in_several_forwards_each_name_and_a_renamed_one():
    from srm_cosim.traces.run import check_case
    from srm_cosim.traces.store import ReferenceCaseError, find_cases
    from srm_cosim.traces.update import update

    sys.modules.pop("srm_cosim.reference", None)
    with pytest.warns(DeprecationWarning):
        old = importlib.import_module("srm_cosim.reference")
    assert (old.find_cases, old.check_case, old.update) == (find_cases, check_case, update)
    assert old.ReferenceError is ReferenceCaseError  # renamed: it shadowed the builtin
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        old.nothing  # noqa: B018


def test_an_old_name_of_a_module_that_became_a_package_forwards():
    from srm_cosim import drive
    from srm_cosim.drive.run import run_length

    with pytest.warns(DeprecationWarning, match="srm_cosim.drive.run_length is now srm_cosim.drive.run.run_length"):
        assert drive.run_length is run_length
    with pytest.raises(AttributeError):
        drive.no_such_name  # noqa: B018


def test_a_user_error_exits_2_and_an_internal_value_error_exits_3(monkeypatch, capsys):
    """The exit-code contract of srm_cosim.cli.app: by class, never by ValueError."""
    from srm_cosim.cli import app, info
    from srm_cosim.errors import SrmCosimError, UserError

    def raising(exc: Exception):
        def command(args):
            raise exc

        return command

    monkeypatch.setattr(info, "cmd_info", raising(UserError("--thing 3: expected a whole number from 1 to 2")))
    assert app.main(["info", "x.fmu"]) == 2
    assert capsys.readouterr().err == "srm-cosim: --thing 3: expected a whole number from 1 to 2\n"
    monkeypatch.setattr(info, "cmd_info", raising(ValueError("math domain error")))
    assert app.main(["info", "x.fmu"]) == 3
    assert "internal error: ValueError: math domain error" in capsys.readouterr().err
    assert issubclass(UserError, SrmCosimError) and issubclass(UserError, ValueError)


def test_each_command_says_in_its_module_what_the_top_level_help_says():
    from srm_cosim.cli.app import COMMANDS, build_parser

    action = next(a for a in build_parser()._actions if a.dest == "command")
    declared = {choice.dest: choice.help for choice in action._choices_actions}
    assert declared == {name: command.help for name, command in COMMANDS.items()}


@pytest.mark.parametrize("name", ["run", "verify", "reference", "export-ssp", "export-fmu", "info", "study"])
def test_each_command_parses_its_own_options(name):
    """The command given gets its whole parser, its sibling declared with it included."""
    from srm_cosim.cli.app import build_parser

    with pytest.raises(SystemExit) as done:
        build_parser([name, "--help"]).parse_args([name, "--help"])
    assert done.value.code == 0


def test_a_command_imports_only_its_own_module():
    """`srm-cosim info` (and --help) start without the study's scipy, the figures' matplotlib or Dask."""
    code = textwrap.dedent(
        """
        import sys
        from srm_cosim.cli.app import build_parser
        build_parser(["info", "x.fmu"]).parse_args(["info", "x.fmu"])
        print(sorted({m.split(".")[0] for m in sys.modules} & {"matplotlib", "dask", "distributed", "ngsolve"}),
              "scipy.optimize" in sys.modules, "srm_cosim.cli.run" in sys.modules)
        """
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["[]", "False", "False"]
