"""`make bench` rows for the time to a first result (issue 20, item 5):

- whole processes, interleaved so a loaded machine slows each alike: `python -c "import numpy,
  fmpy"` (the floor any run pays), `srm-cosim run --stop-time 1 --no-plot` and `srm-cosim verify`
  with the extraction cache warm, and `run` with an empty cache; best and median of REPEATS;
- what is imported and extracted, counted (deterministic where wall times are not): the modules
  `-X importtime` lists for each, the members and bytes of the FMUs extracted;
- in one process, a second run_drive of the default 1 s scenario on a Session: its steps and the
  rest (map, model descriptions, reset and initialization, observer, figures), against a plain C
  loop stepping the same FMUs (benchmarks/c/drive_loop.c).

The children get bytecode (a PYTHONPYCACHEPREFIX of their own, written by a first run) even where
PYTHONDONTWRITEBYTECODE is set, as a user's installed package has.

    python -m benchmarks.startup    these rows only (about half a minute)"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from benchmarks.kernel import c_loop, compile_loop, default_master, plan
from benchmarks.timing import BenchRow
from srm_cosim.cosim.master import Master, Session
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Scenario
from srm_cosim.fmi.cache import HOST_PLATFORM, members_for
from srm_cosim.locations import MODELS, PACKAGE, fmu_path

REPEATS = 7
RUN = ["-m", "srm_cosim.cli", "run", "--stop-time", "1", "--no-plot", "--quiet"]
VERIFY = ["-m", "srm_cosim.cli", "verify"]
BARE = ["-c", "import numpy, fmpy"]


def child_env(work: Path, cache: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(PYTHONPYCACHEPREFIX=str(work / "pycache"), SRM_COSIM_CACHE=str(cache))
    env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE.parent), *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


def process_time(args: list[str], env: dict[str, str], cwd: Path) -> float:
    clock = time.perf_counter()
    subprocess.run([sys.executable, *args], env=env, cwd=cwd, capture_output=True, check=True)
    return time.perf_counter() - clock


def process_times(work: Path) -> dict[str, list[float]]:
    """Wall times [s] of each command as a whole process, interleaved; the cache warm except for
    "run, cold cache", which starts each time on an empty one."""
    env = child_env(work, work / "cache")
    commands = {"bare": BARE, "run": [*RUN, "--output", str(work / "out")], "verify": VERIFY}
    for args in commands.values():
        process_time(args, env, work)  # bytecode written, the cache filled
    times: dict[str, list[float]] = {name: [] for name in [*commands, "run, cold cache"]}
    for k in range(REPEATS):
        for name, args in commands.items():
            times[name].append(process_time(args, env, work))
        cold = child_env(work, work / f"cold-{k}")
        times["run, cold cache"].append(process_time(commands["run"], cold, work))
    return times


def imported_modules(args: list[str], env: dict[str, str], cwd: Path) -> int:
    """How many modules a process imports (the lines of -X importtime)."""
    out = subprocess.run([sys.executable, "-X", "importtime", *args], env=env, cwd=cwd, capture_output=True, text=True)
    return sum(1 for line in out.stderr.splitlines() if line.startswith("import time:") and "|" in line) - 1


def extracted_share() -> tuple[int, int, int, int]:
    """(members extracted, members in the FMUs, bytes extracted, bytes in the FMUs) of our FMUs."""
    wanted = members_for(HOST_PLATFORM)
    counts = [0, 0, 0, 0]
    for model in MODELS:
        with zipfile.ZipFile(fmu_path(model)) as zf:
            for info in zf.infolist():
                if info.is_dir():
                    continue
                counts[1] += 1
                counts[3] += info.file_size
                if wanted(info.filename):
                    counts[0] += 1
                    counts[2] += info.file_size
    return counts[0], counts[1], counts[2], counts[3]


def second_run(repeats: int = 9) -> tuple[float, float, float]:
    """Medians [s] of a second run_drive of the default 1 s scenario on a Session: the whole call,
    its steps (the master's "stepping"), and the plain C loop's steps of the same run."""
    timing: dict[str, float] = {}
    original = Master.run

    def keep_timing(master: Master, *args: object, **kwargs: object) -> object:
        result = original(master, *args, **kwargs)  # type: ignore[arg-type]
        timing.update(master.timing)
        return result

    Master.run = keep_timing  # type: ignore[assignment,method-assign]
    whole, steps = [], []
    try:
        with Session() as session:
            run_drive(Scenario(stop_time=1.0), session=session, progress=False)
            for _ in range(repeats):
                clock = time.perf_counter()
                run_drive(Scenario(stop_time=1.0), session=session, progress=False)
                whole.append(time.perf_counter() - clock)
                steps.append(timing["stepping"])
    finally:
        Master.run = original  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory(prefix="srm_bench_startup_") as folder:
        work = Path(folder)
        driver, text = compile_loop(work / "drive_loop"), plan(default_master(Scenario(stop_time=1.0)), 1.0)
        loop = statistics.median(c_loop(driver, text, work)[0] for _ in range(5))
    return statistics.median(whole), statistics.median(steps), loop


def run() -> list[BenchRow]:
    with tempfile.TemporaryDirectory(prefix="srm_bench_startup_") as folder:
        work = Path(folder)
        times = process_times(work)
        env = child_env(work, work / "cache")
        modules = {name: imported_modules(args, env, work) for name, args in (("bare", BARE), ("run", RUN))}
    best = {name: min(values) for name, values in times.items()}
    median = {name: statistics.median(values) for name, values in times.items()}
    members, all_members, size, all_size = extracted_share()
    whole, steps, loop = second_run()
    rows: list[BenchRow] = [
        ("process: python -c 'import numpy, fmpy' (best / median)", best["bare"], f"s / {median['bare']:.3f} s"),
    ]
    for name, goal in (("run", "srm-cosim run --stop-time 1 --no-plot"), ("verify", "srm-cosim verify")):
        rows.append((f"process: {goal} (best / median)", best[name], f"s / {median[name]:.3f} s"))
        rows.append((f"  {name} / bare import (best, same run)", best[name] / best["bare"], "x"))
    rows += [
        ("process: srm-cosim run, empty extraction cache (best)", best["run, cold cache"], "s"),
        ("modules imported: import numpy, fmpy / srm-cosim run", modules["bare"], f"/ {modules['run']}"),
        ("extracted of our FMUs: members / bytes (of all)", members, f"of {all_members} / {size} of {all_size} B"),
        ("second run_drive on a Session, default 1 s (median)", whole * 1e3, "ms"),
        ("  its steps / the rest (map, set-up, observer, figures)", steps * 1e3, f"ms / {(whole - steps) * 1e3:.2f}"),
        ("  the plain C loop's steps of the same run (drive_loop.c)", loop * 1e3, "ms"),
        ("  second run_drive / plain C loop (goal <= 1.3)", whole / loop, "x"),
    ]
    return rows


if __name__ == "__main__":
    for name, value, unit in run():
        print(f"{name:64s} {value:10.3f} {unit}")
