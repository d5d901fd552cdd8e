"""srm-cosim sweep and its engine: the spec is checked before anything runs; a point runs as
run_drive runs it (bit for bit, serially, on a LocalCluster and on a separately started
scheduler with its workers); a failing point is a row, not the end of the sweep; a killed
worker's points are rescheduled; an interrupted sweep resumes with only the missing points."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from srm_cosim.cli import main
from srm_cosim.drive.run import run_drive
from srm_cosim.drive.scenario import Profile, Scenario, default_map
from srm_cosim.report.sweep import plot_sweep_result
from srm_cosim.sweep.engine import Engine
from srm_cosim.sweep.points import FIGURES, Base, Point, figures_of
from srm_cosim.sweep.run import SweepStopped, run_sweep
from srm_cosim.sweep.spec import load_spec, spec_from_dict
from srm_cosim.sweep.values import SpecError, axis_values

BIN = Path(sys.executable).parent

# short runs at speeds where 0.06 s holds the four electrical periods the figures need
SPEC = """
figures = ["T_avg", "K_pk", "I_cu", "speed_error"]
[base]
stop_time = 0.06
[axes]
method = ["ditc", "dptc"]
speed = [800, 1000]
"plant.R" = [0.5, -1.0]     # -1 Ohm: the plant refuses it at initialization
"""


def write_spec(folder: Path, text: str = SPEC) -> Path:
    path = folder / "sweep.toml"
    path.write_text(text)
    return path


def same(a: Any, b: Any) -> bool:
    """Equal to the bit (NaN equals NaN)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def comparable(table: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A table without what depends on where and when a point ran."""
    return [{k: v for k, v in row.items() if k not in ("wall_s", "cached", "traces")} for row in table]


def assert_same_tables(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> None:
    a, b = comparable(a), comparable(b)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for k in x:
            assert same(x[k], y[k]), (k, x, y)


# --------------------------------------------------------------------------------- the spec
def test_axis_forms_give_the_values_they_say() -> None:
    assert axis_values([1, 2, 3], "a") == [1, 2, 3]
    assert axis_values({"from": 0.0, "to": 1.0, "num": 5}, "a") == [0.0, 0.25, 0.5, 0.75, 1.0]
    log = axis_values({"from": 1e-5, "to": 1e-3, "num": 3, "log": True}, "a")
    assert log[0] == 1e-5 and log[-1] == 1e-3 and math.isclose(log[1], 1e-4, rel_tol=1e-12)
    assert axis_values({"from": 2, "to": 6, "step": 2}, "a") == [2, 4, 6]
    assert axis_values({"from": 0.1, "to": 0.3, "step": 0.1}, "a")[-1] == pytest.approx(0.3)
    assert len(axis_values({"from": 0.1, "to": 0.3, "step": 0.1}, "a")) == 3


def test_points_are_the_product_of_axes_and_zips(tmp_path: Path) -> None:
    spec = spec_from_dict(
        {
            "base": {"stop_time": 0.05},
            "axes": {"method": ["ditc", "dptc"], "controller": {"theta_on": [0.0, 0.01, 0.02]}},
            "zip": [{"speed": [400, 800], "load": [2, 5]}],
        },
        output=tmp_path,
    )
    points = spec.points()
    assert len(points) == 2 * 3 * 2
    assert points[0].values == {"method": "ditc", "controller.theta_on": 0.0, "speed": 400, "load": 2}
    assert points[-1].values == {"method": "dptc", "controller.theta_on": 0.02, "speed": 800, "load": 5}
    last = points[-1]
    assert last.scenario.method == 4 and last.scenario.speed.initial() == 800 and last.scenario.load.initial() == 5
    assert last.overrides == {"controller": {"theta_on": 0.02}}


def test_default_run_length_is_srm_cosim_runs(tmp_path: Path) -> None:
    from srm_cosim.drive.run import machine_geometry, run_length

    spec = spec_from_dict({"axes": {"speed": [100, 800]}}, output=tmp_path)
    geometry = machine_geometry(spec.base.cmap)
    assert geometry is not None
    assert [p.scenario.stop_time for p in spec.points()] == [run_length(s, geometry) for s in (100, 800)]


@pytest.mark.robustness
@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"axes": {"sped": [1, 2]}}, "'sped' is neither a scenario field"),
        ({"axes": {"sped": [1, 2]}}, "did you mean speed"),
        ({"axes": {"plant": {"Rx": [1.0]}}}, "plant (SRMPlant) has no variable 'Rx'; did you mean R"),
        ({"axes": {"plant": {"R": ["high"]}}}, "plant.R: expected a finite number (Real), got 'high'"),
        ({"axes": {"robot": {"R": [1.0]}}}, "no FMU named 'robot'"),
        ({"axes": {"speed": [400, -5]}}, "the drive turns forward only"),
        ({"axes": {"method": ["dtc"]}}, "unknown method 'dtc'"),
        ({"axes": {"load": {"from": 1, "to": 5}}}, "needs num (how many values) or step"),
        ({"axes": {"load": {"from": 0, "to": 5, "num": 3, "log": True}}}, "a log range needs from and to > 0"),
        ({"zip": [{"speed": [1, 2], "load": [1]}]}, "the lists must be equally long"),
        ({"base": {"speed": 400}, "axes": {"speed": [200]}}, "'speed' is both fixed in [base] and an axis"),
        ({"base": {"stop_tme": 0.1}}, "did you mean stop_time"),
        ({"base": {"set": {"plant": {"omega_set": 1.0}}}}, "this input follows the scenario's speed or load"),
        ({"base": {"set": {"controller": {"theta": 1.0}}}}, "is fed by plant.theta"),
        ({"figures": ["K_pp"]}, "unknown figure 'K_pp'"),
        ({"axes": {"speed": [400, 800], "load": [1, 2]}, "plot": [{"x": "speed", "figure": "K_pk"}]}, "y: expected"),
        (
            {
                "axes": {"speed": [400], "load": [1, 2], "method": [1, 4]},
                "plot": [{"x": "speed", "y": "load", "figure": "K_pk"}],
            },
            "the axis method varies too",
        ),
        (
            {"axes": {"speed": [400]}, "traces": {"where": {"speed": 500}}},
            "speed = 500 is not one of the axis's values",
        ),
        ({"traces": {"signals": ["plant.nope"]}}, "'plant.nope' is not an output"),
        ({"axis": {}}, "unknown section axis"),
    ],
)
def test_a_bad_spec_is_one_error_before_anything_runs(tmp_path: Path, data: dict[str, Any], message: str) -> None:
    with pytest.raises(SpecError) as info:
        spec_from_dict(data, origin="s.toml", output=tmp_path)
    assert message in str(info.value)
    assert str(info.value).startswith("s.toml: ")


@pytest.mark.robustness
def test_cli_reports_a_bad_spec_in_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path, '[axes]\n"controller.theta_onn" = [0.0]\n')
    assert main(["sweep", str(spec), "--serial"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "has no variable 'theta_onn'; did you mean theta_on" in err
    assert not (tmp_path / "results").exists()


# ------------------------------------------------------------------------------- running
def test_a_point_runs_as_run_drive_runs_it_and_a_failure_is_a_row(tmp_path: Path) -> None:
    result = run_sweep(write_spec(tmp_path), output=tmp_path / "out", serial=True, progress=False)
    rows = result.rows
    assert len(rows) == 8
    for row in rows:
        if row.values["plant.R"] == -1.0:
            assert row.status == "failed"
            assert "parameter 'R' = -1 Ohm must be >= 0" in row.outcome.message
            assert all(v is None for v in row.outcome.figures.values())
            continue
        assert row.status == "ok", row.outcome.message
        method = {"ditc": 1, "dptc": 4}[row.values["method"]]
        scenario = Scenario(method=method, speed=Profile.constant(row.values["speed"]), stop_time=0.06)
        direct = run_drive(scenario, overrides={"plant": {"R": 0.5}}, progress=False)
        assert row.outcome.figures == figures_of(direct)  # to the bit
        assert row.outcome.figures["K_pk"] is not None
    # the table on disk reads back to the same bits
    import csv

    with (tmp_path / "out" / "sweep.csv").open() as f:
        table = list(csv.DictReader(f))
    for row, disk in zip(result.table(), table):
        for name in ("T_avg", "K_pk", "I_cu"):
            assert (float(disk[name]) if disk[name] else None) == row[name]
        assert disk["status"] == row["status"] and disk["message"] == row["message"]
    assert (tmp_path / "out" / "sweep.parquet").is_file()


def test_cli_sweep_exits_1_when_a_point_failed_and_names_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path)
    assert main(["sweep", str(spec), "--serial", "--quiet", "--output", str(tmp_path / "out")]) == 1
    out = capsys.readouterr().out
    assert "8 points: 4 ok, 4 failed (8 run now, 0 from the cache)" in out
    assert "failed: point 1 (method = ditc, speed = 800, plant.R = -1.0): plant: fmi2ExitInitializationMode" in out


def test_an_interrupted_sweep_resumes_with_only_the_missing_points(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    out = tmp_path / "out"
    seen = []

    def stop_after_three(row: Any) -> None:
        seen.append(row.index)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(SweepStopped) as info:
        run_sweep(spec, output=out, serial=True, progress=False, on_row=stop_after_three)
    assert len(info.value.result.rows) == 3
    assert len(list((out / "cache").glob("*.json"))) == 3
    assert len((out / "sweep.csv").read_text().splitlines()) == 1 + 3  # the finished points are written
    resumed = run_sweep(spec, output=out, serial=True, progress=False)
    assert (resumed.stats.ran, resumed.stats.reused) == (8 - 3, 3)
    assert sorted(r.index for r in resumed.rows if r.cached) == sorted(seen)
    fresh = run_sweep(spec, output=tmp_path / "fresh", serial=True, progress=False)
    assert fresh.stats.ran == 8
    assert_same_tables(resumed.table(), fresh.table())
    again = run_sweep(spec, output=out, serial=True, progress=False, fresh=True)
    assert (again.stats.ran, again.stats.reused) == (8, 0)


def test_the_cache_key_follows_the_fmu_contents_not_its_path(tmp_path: Path, plant_fmu: Path) -> None:
    import shutil

    copy = tmp_path / "elsewhere" / "SRMPlant.fmu"
    copy.parent.mkdir()
    shutil.copy(plant_fmu, copy)
    text = SPEC.replace("[base]\n", f'[base]\nplant = "{copy}"\n')
    first = run_sweep(write_spec(tmp_path, text), output=tmp_path / "out", serial=True, progress=False)
    assert first.stats.ran == 8
    moved = tmp_path / "moved" / "SRMPlant.fmu"
    moved.parent.mkdir()
    shutil.move(copy, moved)
    again = run_sweep(
        write_spec(tmp_path, text.replace(str(copy), str(moved))), output=tmp_path / "out", serial=True, progress=False
    )
    assert (again.stats.ran, again.stats.reused) == (0, 8)
    # other bytes, another key: one FMU hash changed
    from srm_cosim.sweep.cache import base_identity, fmu_hashes, point_key

    base = again.spec.base
    hashes = fmu_hashes(base.cmap)
    point = again.spec.points()[0]
    other = {**hashes, "plant": "0" * 64}
    assert point_key(base_identity(base, hashes), point) != point_key(base_identity(base, other), point)


# ------------------------------------------------------------------------------ on Dask
@pytest.fixture(scope="module")
def local_client() -> Iterator[Any]:
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            yield client


@pytest.mark.slow
def test_a_localcluster_sweep_equals_the_serial_one_bit_for_bit(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    serial = run_sweep(spec, output=tmp_path / "serial", serial=True, progress=False)
    said: list[str] = []
    parallel = run_sweep(spec, output=tmp_path / "dask", workers=2, progress=False, say=said.append)
    assert "local Dask cluster: 2 worker process(es), 1 thread each; dashboard" in said[0]
    assert parallel.stats.ran == 8
    assert_same_tables(serial.table(), parallel.table())
    assert {row.status for row in parallel.rows} == {"ok", "failed"}
    assert (tmp_path / "serial" / "sweep.csv").read_text().count("\n") == 9
    workers = {row.outcome.worker for row in parallel.rows}
    assert os.getpid() not in {int(w.rsplit(":", 1)[1]) for w in workers}  # ran in the workers, not here


def extractions() -> dict[str, str]:
    """In a worker: the FMU files this process has extracted, and where to."""
    from srm_cosim.fmi import fmu

    return {key[0]: folder for key, folder in fmu._UNPACKED.items()}


@pytest.mark.slow
def test_each_worker_extracts_an_fmu_once_from_the_bytes_it_got(
    local_client: Any, plant_fmu: Path, controller_fmu: Path
) -> None:
    base = Base(default_map(plant_fmu, controller_fmu))
    points = [Point(Scenario(speed=Profile.constant(s), stop_time=0.02)) for s in (400, 500, 600, 700, 800, 900)]
    with Engine(client=local_client, progress=False, batch=1) as engine:
        first = engine.run(base, points)
        after_first = local_client.run(extractions)
        second = engine.run(base, points[::-1])
        after_second = local_client.run(extractions)
    assert all(row.status == "ok" for row in first + second)
    assert after_first == after_second  # more runs, no new extraction
    for unpacked in after_first.values():
        assert len(unpacked) <= 2, unpacked  # one folder per FMU, whatever the number of runs
        for path in unpacked:  # the copies written from the uploaded bytes, not our dist/ files
            assert Path(path).name in ("SRMPlant.fmu", "DPTCController.fmu")
            assert Path(path).parent.parent.name.startswith("srm-cosim-fmus-")
            assert Path(path).resolve() not in (plant_fmu.resolve(), controller_fmu.resolve())


async def kill_if_running(note: str, dask_worker: Any = None) -> None:
    """On a worker's event loop (a coroutine that awaits nothing): when the worker is running a
    point, write down its pid and the point's key, then SIGKILL this process (the first worker
    to get there; the others do nothing)."""
    executing = [str(ts.key) for ts in dask_worker.state.executing]
    if not executing:
        return
    try:
        fd = os.open(note + ".lock", os.O_CREAT | os.O_EXCL)
    except FileExistsError:
        return
    os.close(fd)
    partial = note + ".part"
    Path(partial).write_text(json.dumps({"pid": os.getpid(), "keys": executing}))
    os.replace(partial, note)
    os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.slow
def test_a_killed_worker_s_points_are_rescheduled(tmp_path: Path, local_client: Any) -> None:
    """SIGKILL of a worker process while it runs a point: every point still completes, the killed
    one run again elsewhere, with the serial run's figures."""
    base = Base(default_map())
    # runs of about 0.1 s each (0.4 s simulated), so that a worker is busy when it is killed
    points = [
        Point(Scenario(method=m, speed=Profile.constant(s), stop_time=0.4), values={"method": m, "speed": s})
        for m in (1, 4)
        for s in (600, 700, 800, 900, 1000)
    ]
    note = tmp_path / "killed.json"
    killed: list[int] = []
    lost: list[int] = []  # the points the killed worker was running

    def kill_a_busy_worker(row: Any) -> None:
        """Once: a worker kills itself from its event loop while it runs a point, so the point
        cannot have been reported done (the loop that would report it is the one killing)."""
        if killed:
            return
        for worker, keys in local_client.processing().items():
            if keys:
                local_client.run(kill_if_running, str(note), workers=[worker], wait=False)
        deadline = time.monotonic() + 10
        while not note.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        if note.exists():  # else no worker was in a point just then: the next row tries again
            data = json.loads(note.read_text())
            killed.append(data["pid"])
            lost.extend(int(i) for key in data["keys"] for i in key.split("-")[2].split("_"))

    with Engine(client=local_client, progress=False, batch=1) as engine:
        rows = engine.run(base, points, on_row=kill_a_busy_worker)
    assert killed and lost
    assert len(rows) == len(points) and all(row.status == "ok" for row in rows), [r.outcome.message for r in rows]
    for i in lost:  # run again, by another worker process
        assert rows[i].outcome.worker.rsplit(":", 1)[1] != str(killed[0])
    with Engine(serial=True, progress=False) as engine:
        serial = engine.run(base, points)
    for a, b in zip(rows, serial):
        assert a.outcome.figures == b.outcome.figures
    local_client.wait_for_workers(2, timeout=60)  # the nanny restarted it, for the next test


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture()
def separate_cluster(tmp_path: Path) -> Iterator[str]:
    """`dask scheduler` and `dask worker` (2 processes) on 127.0.0.1, started here and stopped at
    teardown, the workers in their own folder with no FMU folder of ours (SRM_COSIM_FMU_DIR points
    nowhere): the FMUs must reach them as bytes."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path / "dask-logs"
    logs.mkdir()
    work = tmp_path / "worker-home"
    work.mkdir()
    env = {**os.environ, "SRM_COSIM_FMU_DIR": str(tmp_path / "no-fmus-here")}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    procs = []
    try:
        procs.append(
            subprocess.Popen(
                [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                stdout=(logs / "scheduler.log").open("w"),
                stderr=subprocess.STDOUT,
                start_new_session=True,
                env=env,
            )
        )
        procs.append(
            subprocess.Popen(
                [
                    str(BIN / "dask"),
                    "worker",
                    address,
                    "--nworkers",
                    "2",
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                    "--no-dashboard",
                    "--local-directory",
                    str(work),
                ],
                stdout=(logs / "worker.log").open("w"),
                stderr=subprocess.STDOUT,
                start_new_session=True,
                cwd=work,
                env=env,
            )
        )
        from distributed import Client

        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout="5s") as client:
                    client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                    raise RuntimeError(
                        "the dask scheduler/worker did not come up: "
                        + (logs / "scheduler.log").read_text()[-2000:]
                        + (logs / "worker.log").read_text()[-2000:]
                    ) from None
                time.sleep(0.5)
        yield address
    finally:
        for proc in reversed(procs):  # the workers first, each by its own process group
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
        for proc in reversed(procs):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)


@pytest.mark.slow
def test_a_separately_started_cluster_gives_the_same_table(tmp_path: Path, separate_cluster: str) -> None:
    spec = write_spec(tmp_path)
    serial = run_sweep(spec, output=tmp_path / "serial", serial=True, progress=False)
    said: list[str] = []
    remote = run_sweep(spec, output=tmp_path / "remote", scheduler=separate_cluster, progress=False, say=said.append)
    assert said == [f"Dask scheduler {separate_cluster}: 2 worker(s)"]
    assert remote.stats.ran == 8
    assert_same_tables(serial.table(), remote.table())
    assert (tmp_path / "serial" / "sweep.csv").read_text().splitlines()[0] == (
        tmp_path / "remote" / "sweep.csv"
    ).read_text().splitlines()[0]


@pytest.mark.slow
def test_ctrl_c_stops_a_cluster_sweep_and_the_rerun_runs_only_the_rest(tmp_path: Path) -> None:
    """Ctrl-C (SIGINT to the process group) of `srm-cosim sweep` on a local cluster mid-sweep:
    exit 130 with the finished points kept; the rerun runs exactly the missing ones."""
    text = SPEC.replace("stop_time = 0.06", "stop_time = 0.3").replace(
        "speed = [800, 1000]", "speed = [600, 700, 800, 900, 1000]"
    )
    spec = write_spec(tmp_path, text)
    out = tmp_path / "out"
    cache = out / "cache"
    proc = subprocess.Popen(
        [str(BIN / "srm-cosim"), "sweep", str(spec), "--workers", "1", "--quiet", "--output", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, which the Ctrl-C below goes to
    )
    try:
        deadline = time.monotonic() + 120
        while len(list(cache.glob("*.json"))) < 3:
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the command and its cluster's workers
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "interrupted: " in err and "run again to continue" in err
    assert "Traceback" not in err  # the workers leave the Ctrl-C to the sweep
    done = len(list(cache.glob("*.json")))
    assert 3 <= done < 20
    resumed = run_sweep(spec, output=out, serial=True, progress=False)
    assert (resumed.stats.ran, resumed.stats.reused) == (20 - done, done)
    assert len(resumed.rows) == 20


def test_figures_are_the_engine_s_list() -> None:
    assert set(FIGURES) >= {"T_avg", "K_pk", "K_rms", "I_cu", "i_peak", "speed_error", "T_min"}


@pytest.mark.slow
def test_the_table_on_the_engine_is_the_serial_table(tmp_path: Path) -> None:
    from srm_cosim.cli.table import run_table
    from srm_cosim.paper.table import markdown

    serial = run_table(tmp_path / "serial", speeds=[800.0], methods=[1, 4], progress=False)
    engine = run_table(tmp_path / "dask", speeds=[800.0], methods=[1, 4], progress=False, workers=2)
    assert markdown(serial) == markdown(engine)
    for a, b in zip(serial, engine):
        assert a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    for name in ("table.csv", "table.md", "comparison_800rpm.png"):
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes()


ROOT = Path(__file__).resolve().parents[1]


def test_a_sweep_over_a_map_s_own_controller_runs_as_run_drive(tmp_path: Path, hysteresis_fmu: Path) -> None:
    from srm_cosim.cosim.connections import load_map

    map_path = ROOT / "tests" / "maps" / "hysteresis.toml"
    text = f'[base]\nconnections = "{map_path}"\nstop_time = 0.2\n[axes]\n"hyst.current_ref" = [5.0, 7.0]\n'
    result = run_sweep(write_spec(tmp_path, text), output=tmp_path / "out", serial=True, progress=False)
    assert [row.status for row in result.rows] == ["ok", "ok"]
    for row in result.rows:
        direct = run_drive(
            Scenario(stop_time=0.2),
            cmap=load_map(map_path),
            overrides={"hyst": {"current_ref": row.values["hyst.current_ref"]}},
            progress=False,
        )
        assert row.outcome.figures == figures_of(direct)
    assert result.rows[0].outcome.figures["I_cu"] != result.rows[1].outcome.figures["I_cu"]


@pytest.mark.robustness
def test_a_scenario_axis_the_map_sets_itself_is_refused(tmp_path: Path) -> None:
    map_path = ROOT / "docs" / "examples" / "default_map.toml"
    text = f'[base]\nconnections = "{map_path}"\n[axes]\nmethod = ["ditc", "dptc"]\n'
    with pytest.raises(
        SpecError, match=r"method: the map sets controller.method = 4 \(\[fmus.controller.parameters\]\)"
    ):
        load_spec(write_spec(tmp_path, text))


def test_a_sweep_over_an_ssp_runs_as_run_drive_on_it(tmp_path: Path, plant_fmu: Path, controller_fmu: Path) -> None:
    from srm_cosim.interop.ssp import export_drive_ssp, read_ssp, scenario_of

    ssp, _ = export_drive_ssp(tmp_path / "drive.ssp", default_map(plant_fmu, controller_fmu))
    text = f'[base]\nssp = "{ssp}"\nparameter_set = "dptc_800rpm"\nstop_time = 0.06\n'
    text += '[axes]\n"plant.U_dc" = [250.0, 300.0]\n'
    result = run_sweep(write_spec(tmp_path, text), output=tmp_path / "out", serial=True, progress=False)
    system = read_ssp(ssp, "dptc_800rpm")
    for row in result.rows:
        assert row.status == "ok", row.outcome.message
        direct = run_drive(
            scenario_of(system, 0.06),
            cmap=system.cmap,
            overrides={"plant": {"U_dc": row.values["plant.U_dc"]}},
            progress=False,
            apply_scenario=False,
        )
        assert row.outcome.figures == figures_of(direct)
    bad = text.replace("[axes]\n", "[axes]\nspeed = [400]\n")
    with pytest.raises(SpecError, match="the SSP sets this"):
        load_spec(write_spec(tmp_path, bad))


def test_dry_run_lists_the_points(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", str(write_spec(tmp_path)), "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("8 points over method, speed, plant.R")
    assert out[1] == "  0: method = ditc, speed = 800, plant.R = 0.5  (0.06 s)"
    assert not (tmp_path / "results").exists()


@pytest.mark.robustness
def test_a_scheduler_that_cannot_be_reached_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sweep", str(write_spec(tmp_path)), "--scheduler", "nonsense", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "srm-cosim: Dask scheduler nonsense: cannot connect (missing port number in address 'nonsense')"


def test_traces_of_the_points_asked_for_and_the_plots(tmp_path: Path) -> None:
    import csv

    text = (
        SPEC
        + '[traces]\npoints = [0]\nwhere = [{ method = "dptc", speed = 1000, plant = { R = 0.5 } }]\n'
        + 'signals = ["plant.omega", "plant.T_e_mean"]\n'
        + '[[plot]]\nx = "speed"\ny = "method"\nfigure = "K_pk"\nwhere = { "plant.R" = 0.5 }\n'
        + '[[plot]]\nx = "speed"\ny = "method"\nfigure = "I_cu"\nkind = "lines"\nwhere = { "plant.R" = 0.5 }\n'
    )
    result = run_sweep(write_spec(tmp_path, text), output=tmp_path / "out", serial=True, progress=False)
    assert not list((tmp_path / "out").glob("*.png"))  # run_sweep returns the table; report draws the plots
    drawn = plot_sweep_result(result)
    kept = {row.index: row.traces_dir for row in result.rows if row.traces_dir is not None}
    assert sorted(kept) == [0, 6]  # point 0; dptc at 1000 rpm with R = 0.5
    scenario = Scenario(method=4, speed=Profile.constant(1000), stop_time=0.06)
    direct = run_drive(scenario, overrides={"plant": {"R": 0.5}}, progress=False).result.of("plant")
    folder = kept[6]
    assert folder is not None and sorted(p.name for p in folder.iterdir()) == ["plant.csv"]
    with (folder / "plant.csv").open() as f:
        rows = list(csv.reader(f, quoting=csv.QUOTE_NONNUMERIC))
    header = rows[0]
    assert header[0] == "time" and sorted(header[1:]) == ["T_e_mean", "omega"]  # only those asked for
    for name in header:
        assert [r[header.index(name)] for r in rows[1:]] == list(direct[name])  # every bit
    plots = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    assert plots == ["heatmap_K_pk_speed_method_plant.R=0.5.png", "lines_I_cu_speed_method_plant.R=0.5.png"]
    assert sorted(p.name for p in drawn) == plots
    table = result.table()
    assert table[6]["traces"] == str(folder) and "traces" not in table[1]


def test_fresh_clears_only_the_cache_s_own_entries(tmp_path: Path) -> None:
    spec = write_spec(tmp_path, 'cache = "."\n' + SPEC)
    keep = tmp_path / "mine"
    keep.mkdir()
    (keep / "notes.json").write_text("{}")
    (tmp_path / "other.json").write_text("{}")
    run_sweep(spec, output=tmp_path / "out", serial=True, progress=False)
    assert len(list(tmp_path.glob("*.json"))) == 8 + 1
    again = run_sweep(spec, output=tmp_path / "out", serial=True, progress=False, fresh=True)
    assert again.stats.ran == 8
    assert (keep / "notes.json").is_file() and (tmp_path / "other.json").is_file()


@pytest.mark.robustness
@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"base": 3}, "base: expected a [base] table, got 3"),
        ({"axes": 3}, "axes: expected an [axes] table"),
        ({"base": {"set": 3}}, "base.set: expected a table of <fmu>.<parameter> = value"),
        ({"zip": 3}, "zip: expected [[zip]] tables"),
        ({"zip": [3]}, "zip #1: expected a table of names and equally long lists"),
        ({"traces": {"points": 3}}, "traces.points: expected a list of point numbers"),
        ({"traces": {"where": 3}}, "traces.where: expected a table of axis = value, or a list of them"),
        ({"traces": {"signals": "plant.omega"}}, "traces.signals: expected a list of <fmu>.<output> names"),
        ({"plot": 3}, "plot: expected [[plot]] tables"),
        ({"output": 3}, "output: expected a folder path, got 3"),
        ({"cache": ["x"]}, "cache: expected a folder path"),
        ({"base": {"plant": "/no/such/plant.fmu"}}, "FMU '/no/such/plant.fmu' does not exist"),
    ],
)
def test_a_spec_entry_of_the_wrong_kind_is_a_spec_error(tmp_path: Path, data: dict[str, Any], message: str) -> None:
    with pytest.raises(SpecError) as info:
        spec_from_dict(data, origin="s.toml", output=tmp_path)
    assert message in str(info.value)
    assert str(info.value).startswith("s.toml: ") and not str(info.value).startswith("s.toml: s.toml")


@pytest.mark.robustness
def test_a_section_of_the_wrong_kind_is_exit_2_not_an_internal_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = write_spec(tmp_path, "base = 3\n")
    assert main(["sweep", str(spec), "--dry-run"]) == 2
    assert capsys.readouterr().err.strip() == f"srm-cosim: {spec}: base: expected a [base] table, got 3"


def test_run_sweep_takes_plots_no_more_and_says_so(tmp_path: Path) -> None:
    text = SPEC.replace('"plant.R" = [0.5, -1.0]     # -1 Ohm: the plant refuses it at initialization', "")
    text += '[[plot]]\nx = "speed"\ny = "method"\nfigure = "K_pk"\n'
    with pytest.warns(DeprecationWarning, match="plot_sweep_result"):
        result = run_sweep(write_spec(tmp_path, text), output=tmp_path / "out", serial=True, progress=False, plots=True)
    assert [p.name for p in result.written] == ["sweep.csv", "sweep.parquet"]
    assert not list((tmp_path / "out").glob("*.png"))


def test_the_0_1_names_of_sweep_and_engine_are_forwarded_with_a_warning() -> None:
    import importlib
    import warnings

    import srm_cosim.sweep
    from srm_cosim.sweep.cache import PointCache
    from srm_cosim.sweep.run import describe
    from srm_cosim.sweep.values import SCENARIO_FIELDS

    with pytest.warns(DeprecationWarning, match=r"srm_cosim.sweep.Cache is now srm_cosim.sweep.cache.PointCache"):
        assert srm_cosim.sweep.Cache is PointCache
    with pytest.warns(DeprecationWarning, match=r"srm_cosim.sweep.describe is now srm_cosim.sweep.run.describe"):
        assert srm_cosim.sweep.describe is describe
    with pytest.warns(DeprecationWarning):
        assert srm_cosim.sweep.SCENARIO_FIELDS is SCENARIO_FIELDS
    assert srm_cosim.sweep.run_sweep is run_sweep  # the subpackage's own API: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the module path's own warning (_compat)
        old = importlib.import_module("srm_cosim.engine")
    with pytest.warns(DeprecationWarning, match=r"srm_cosim.engine.Cache is now srm_cosim.sweep.cache.PointCache"):
        assert old.Cache is PointCache
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        names = ("Engine", "Base", "Point", "Row", "FIGURES", "execute", "point_key", "local_fmu", "SchedulerError")
        assert all(getattr(old, name) is not None for name in names)
    with pytest.raises(AttributeError):
        srm_cosim.sweep.method_label  # noqa: B018 (referenced nowhere: removed)


def test_a_missing_sweep_extra_is_one_line_and_the_cache_is_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 22, item 1: without distributed, `sweep --fresh` printed an internal error after
    --fresh had emptied the cache. Now the extra is named in one line (exit 2) before anything
    on disk changes; --serial still runs."""
    spec = write_spec(tmp_path)
    out = ["--output", str(tmp_path / "out"), "--quiet", "--no-plot"]
    assert main(["sweep", str(spec), "--serial", *out]) == 1  # its R = -1 points fail
    cache = tmp_path / "out" / "cache"
    before = sorted(p.name for p in cache.rglob("*") if p.is_file())
    assert before
    capsys.readouterr()
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if the extra were not installed
    assert main(["sweep", str(spec), "--fresh", *out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'srm-cosim[sweep]'" in err and "distributed is not installed" in err
    assert sorted(p.name for p in cache.rglob("*") if p.is_file()) == before


def _contrast(a: Any, b: Any) -> float:
    from matplotlib.colors import to_rgba

    from srm_cosim.report.sweep import _luminance

    la, lb = sorted((_luminance(to_rgba(a)), _luminance(to_rgba(b))), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def test_sweep_plots_label_their_units_and_write_readable_values(tmp_path: Path) -> None:
    """Issue 22, item 6: axes read `speed` and `load` without units, titles `load = 4`, the cell
    values were ~6 pt black on dark viridis cells. Now every axis has its unit (scenario fields,
    and an FMU parameter's from its model description), the title's fixed values theirs, and each
    cell's value contrasts with the cell by at least WCAG's 4.5:1."""
    from srm_cosim.report.sweep import sweep_figure
    from srm_cosim.sweep.run import run_sweep
    from srm_cosim.sweep.spec import load_spec

    text = SPEC.replace(
        '"plant.R" = [0.5, -1.0]     # -1 Ohm: the plant refuses it at initialization', '"plant.R" = [0.5, 0.9]'
    )
    text += '[[plot]]\nx = "speed"\ny = "plant.R"\nfigure = "K_pk"\nkind = "heatmap"\nwhere = { method = "dptc" }\n'
    text += '[[plot]]\nx = "speed"\ny = "method"\nfigure = "I_cu"\nkind = "lines"\nwhere = { "plant.R" = 0.5 }\n'
    spec = load_spec(write_spec(tmp_path, text), tmp_path / "out")
    result = run_sweep(spec, serial=True, progress=False)
    heat = sweep_figure(spec, result.table(), spec.plots[0])
    ax = heat.axes[0]
    assert ax.get_xlabel() == "speed [rpm]" and ax.get_ylabel() == "plant.R [Ohm]"
    assert "method = dptc" in ax.get_title()
    image = ax.get_images()[0]
    cells = image.get_cmap()(image.norm(image.get_array()))
    for label in ax.texts:
        i, j = (round(c) for c in label.get_position())
        assert label.get_fontsize() >= 8 and _contrast(label.get_color(), cells[j, i]) >= 4.5, label.get_text()
    lines = sweep_figure(spec, result.table(), spec.plots[1]).axes[0]
    assert lines.get_xlabel() == "speed [rpm]" and lines.get_ylabel() == "I_cu [A]"
    assert "(plant.R = 0.5 Ohm)" in lines.get_title()
