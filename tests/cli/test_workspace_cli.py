"""``cablekit workspace``: chunked Dask runs, resumable Zarr store, real schedulers, bad input."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import zarr

import cablekit
from cablekit.cli import main
from cablekit.control import batch, workspace
from cablekit.control import workspace_study as study
from cablekit.control.workspace_study import store as zstore
from cablekit.viz import workspace as pictures

#: A small cogiro8 grid: 15 x 11 x 5 = 825 poses with verdicts of both kinds.
BOX = ["-7", "7", "-5", "5", "0.5", "5"]
STEP = "1.0"
DASK = Path(sys.executable).parent / "dask"


def store(out):
    return zarr.open_group(str(Path(out) / "workspace.zarr"), mode="r")


def run_cli(out, *extra):
    args = ["workspace", "cogiro8", "--box", *BOX, "--step", STEP, "--out", str(out)]
    return main([*args, "--workers", "1", *extra])


def test_a_run_equals_the_serial_evaluation_whatever_the_chunk_size(tmp_path, capsys, monkeypatch):
    assert run_cli(tmp_path / "a", "--chunk", "128") == 0
    assert run_cli(tmp_path / "b", "--chunk", "1000") == 0
    a, b = store(tmp_path / "a"), store(tmp_path / "b")
    poses = np.asarray(a["poses"][:])
    assert poses.shape == (825, 6)
    serial = workspace.evaluate(cablekit.load_robot("cogiro8"), poses)
    np.testing.assert_array_equal(a["feasible"][:], serial.feasible)
    np.testing.assert_array_equal(a["margin"][:], serial.margin)
    np.testing.assert_array_equal(b["feasible"][:], serial.feasible)
    np.testing.assert_array_equal(b["margin"][:], serial.margin)
    np.testing.assert_array_equal(b["poses"][:], poses)
    assert a.attrs["done_chunks"] == list(range(7)) and b.attrs["done_chunks"] == [0]
    summary = json.loads((tmp_path / "a" / "workspace_summary.json").read_text())
    assert summary["poses"] == 825
    assert summary["fraction_feasible"] == pytest.approx(serial.feasible.mean())
    assert summary["volume_m3"] == pytest.approx(serial.feasible.sum() * 1.0)
    assert summary["margin_N"]["min"] == pytest.approx(np.nanmin(serial.margin))
    assert 0 < summary["fraction_feasible"] < 1
    # read back in blocks of 2 chunks (256 poses, the last one partial): the same summary
    monkeypatch.setattr(zstore, "READ_BLOCK", 300)
    grid = study.plan_grid(cablekit.load_robot("cogiro8"), [float(v) for v in BOX], 1.0, None)
    stats = study.RunStats(summary["chunks"], summary["chunks_computed_this_run"],
                            summary["poses_per_second"], summary["seconds"])  # fmt: skip
    blocks = study.summarize(a, grid, 1.0, stats)
    assert blocks.pop("margin_N") == pytest.approx(summary.pop("margin_N"), rel=1e-12)
    assert blocks == summary
    assert sorted(p.name for p in (tmp_path / "a").glob("workspace_z*.png")) == [
        "workspace_z0.png", "workspace_z2.png", "workspace_z4.png",
    ]  # fmt: skip
    captured = capsys.readouterr()
    assert "chunks 7/7" in captured.err and "poses/s" in captured.err and "ETA" in captured.err
    assert "computed 7 of 7 chunks" in captured.out


def test_clearance_adds_the_interference_check(tmp_path, capsys):
    from cablekit.control.interference import interference

    assert run_cli(tmp_path, "--chunk", "400", "--clearance", "0.3") == 0
    got = store(tmp_path)
    poses = np.asarray(got["poses"][:])
    robot = cablekit.load_robot("cogiro8")
    serial = workspace.evaluate(robot, poses)
    clear = interference(robot, poses, 0.3).clear
    np.testing.assert_array_equal(got["feasible"][:], serial.feasible & clear)
    assert (serial.feasible & ~clear).any()  # the check changed some verdicts
    assert got.attrs["spec"]["clearance"] == 0.3
    assert run_cli(tmp_path / "bad", "--clearance", "-1") == 2


def test_an_interrupted_run_resumes_with_only_the_missing_chunks(tmp_path, monkeypatch):
    robot = cablekit.load_robot("cogiro8")
    grid = study.plan_grid(robot, [float(b) for b in BOX], float(STEP), None)
    stored = []

    def stop_after_three(index):
        stored.append(index)
        if len(stored) == 3:
            raise KeyboardInterrupt  # Ctrl-C after three chunks are stored

    with pytest.raises(KeyboardInterrupt):
        study.run_workspace("cogiro8", grid, tmp_path, chunk=100, workers=1,
                             on_chunk=stop_after_three)  # fmt: skip
    assert sorted(store(tmp_path).attrs["done_chunks"]) == sorted(stored)
    again = []
    stats = study.run_workspace("cogiro8", grid, tmp_path, chunk=100, workers=1,
                                 on_chunk=again.append)  # fmt: skip
    assert stats.chunks == 9 and stats.computed == 6
    assert sorted(again) == sorted(set(range(9)) - set(stored))
    serial = workspace.evaluate(robot, grid.poses(0, grid.size))
    np.testing.assert_array_equal(store(tmp_path)["margin"][:], serial.margin)
    # a finished run computes nothing
    assert study.run_workspace("cogiro8", grid, tmp_path, chunk=100, workers=1).computed == 0


def test_a_killed_process_resumes_with_only_the_missing_chunks(tmp_path):
    cmd = [
        sys.executable, "-m", "cablekit", "workspace", "cogiro8", "--box", "-7", "7", "-5", "5",
        "0.5", "5", "--step", "0.25", "--chunk", "1000", "--workers", "1", "--out", str(tmp_path),
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, cwd=tmp_path)  # fmt: skip
    deadline = time.monotonic() + 300  # generous: a loaded machine starts a cluster slowly
    done = []
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            done = store(tmp_path).attrs["done_chunks"]
        except Exception:  # the store is still being created
            done = []
        if len(done) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the run, its cluster and its workers
    proc.wait()
    done = list(store(tmp_path).attrs["done_chunks"])
    total = 45  # 57 x 41 x 19 = 44403 poses in chunks of 1000
    assert 2 <= len(done) < total
    assert main([*cmd[3:]]) == 0
    summary = json.loads((tmp_path / "workspace_summary.json").read_text())
    assert summary["chunks"] == total
    assert summary["chunks_computed_this_run"] == total - len(done)
    poses = np.asarray(store(tmp_path)["poses"][:])
    serial = workspace.evaluate(cablekit.load_robot("cogiro8"), poses)
    np.testing.assert_array_equal(store(tmp_path)["feasible"][:], serial.feasible)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.skipif(not DASK.exists() and shutil.which("dask") is None, reason="no dask CLI")
def test_a_real_scheduler_and_two_workers_through_scheduler(tmp_path):
    dask_cli = str(DASK) if DASK.exists() else shutil.which("dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        subprocess.Popen([dask_cli, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                          "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ]  # fmt: skip
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [dask_cli, "worker", address, "--nthreads", "1", "--no-dashboard",
                 "--host", "127.0.0.1"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            ))  # fmt: skip
        from distributed import Client

        with Client(address, timeout="20s") as client:
            client.wait_for_workers(2, timeout=20)
            assert len(client.scheduler_info()["workers"]) == 2
        out = tmp_path / "remote"
        args = ["workspace", "cogiro8", "--box", *BOX, "--step", STEP, "--out", str(out)]
        assert main([*args, "--chunk", "100", "--scheduler", address]) == 0
        poses = np.asarray(store(out)["poses"][:])
        serial = workspace.evaluate(cablekit.load_robot("cogiro8"), poses)
        np.testing.assert_array_equal(store(out)["margin"][:], serial.margin)
        assert store(out).attrs["done_chunks"] == list(range(9))
        with Client(address, timeout="20s") as client:  # the tasks set the workers' heap
            applied = client.run(lambda: batch.keep_heap.cache_info().currsize)
            assert sum(applied.values()) >= 1  # by a task, before anything here called it
            assert list(client.run(batch.keep_heap).values()) == [True, True]
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            proc.wait(timeout=10)


def test_the_embedded_cluster_runs_quiet_and_leaves_the_callers_settings_alone():
    import dask
    import distributed  # noqa: F401  (its import adds its settings' defaults to dask.config)

    before = {key: dask.config.get(key) for key in batch.QUIET_CLUSTER}
    assert before != batch.QUIET_CLUSTER  # Dask's defaults differ: the test can fail
    client = batch.connect(None, 1)
    try:
        settings = client.run(lambda: {key: dask.config.get(key) for key in batch.QUIET_CLUSTER})
    finally:
        batch.close(client, None)
    assert list(settings.values()) == [batch.QUIET_CLUSTER]
    assert {key: dask.config.get(key) for key in batch.QUIET_CLUSTER} == before


def test_the_embedded_cluster_freezes_a_worker_only_at_its_teardown():
    import gc

    from cablekit.control.batch.teardown import FreezeAtTeardown

    client = batch.connect(None, 1)
    try:
        serving = client.run(gc.get_freeze_count)
        client.unregister_worker_plugin(FreezeAtTeardown.name)  # its teardown, as at the close
        closing = client.run(gc.get_freeze_count)
    finally:
        batch.close(client, None)
    assert list(serving.values()) == [0]  # a worker at work collects as usual
    assert all(count > 1000 for count in closing.values())  # its exit will not walk them
    assert gc.get_freeze_count() == 0  # the client's own collector is left alone


def test_the_heap_setting_leaves_a_process_that_is_not_a_worker_alone():
    assert batch.keep_heap() is False


# -- bad input: one line, exit 2 -----------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--box", "1", "0", "-5", "5", "0.5", "5", "--step", "1"], "--box x: 1.0 .. 0.0 is empty"),
        (["--box", *BOX, "--step", "0"], "--step 0.0 is not valid; valid: a finite step > 0"),
        (["--box", *BOX, "--step", "-1"], "--step -1.0 is not valid"),
        (["--box", *BOX, "--step", "nan"], "--step nan is not valid"),
        (["--box", *BOX, "--step", "1e-6"], "poses; valid: at most 1e+10"),
        (["--box", *BOX, "--step", "1", "--chunk", "0"], "--chunk 0 is not valid"),
        (["--box", *BOX, "--step", "1", "--rpy", "0", "nan", "0"], "--rpy"),
    ],
)
def test_bad_grids_are_refused_before_any_work(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["workspace", "cogiro8", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cablekit: error: ") and message in err, err
    assert not (out / "workspace.zarr").exists()


def test_a_grid_larger_than_the_free_disk_is_refused_with_the_estimate(tmp_path, capsys,
                                                                       monkeypatch):  # fmt: skip
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(zstore.shutil, "disk_usage", lambda _: usage._replace(free=1000))
    assert run_cli(tmp_path) == 2
    err = capsys.readouterr().err
    assert "needs up to" in err and "GB free" in err and "larger --step" in err
    assert not (tmp_path / "workspace.zarr").exists()


@pytest.mark.parametrize(
    ("size", "chunk"),
    [(825, 5_000), (120_000, 5_000), (120_001, 5_001), (500_000, 20_834),
     (962_780, 40_000), (10**7, 40_000)],
)  # fmt: skip
def test_the_default_chunk_is_the_grid_in_24_tasks_within_5000_to_40000_poses(size, chunk):
    assert study.default_chunk(size) == chunk


def test_without_chunk_a_run_uses_the_default_and_resumes_with_other_workers(tmp_path, capsys):
    args = ["workspace", "cogiro8", "--box", *BOX, "--step", STEP, "--out", str(tmp_path)]
    assert main([*args, "--workers", "1"]) == 0
    assert store(tmp_path).attrs["spec"]["chunk"] == study.default_chunk(825) == 5_000
    assert "computed 1 of 1 chunks" in capsys.readouterr().out
    assert main([*args, "--workers", "2"]) == 0  # the default does not depend on --workers
    assert "computed 0 of 1 chunks" in capsys.readouterr().out


def test_a_worker_loads_each_robot_once():
    assert study.cached_robot("cogiro8") is study.cached_robot("cogiro8")  # not once per task


def test_a_chunk_larger_than_the_memory_is_refused(tmp_path, capsys):
    assert run_cli(tmp_path, "--chunk", str(10**12)) == 2
    assert "of memory" in capsys.readouterr().err


def test_an_unreachable_scheduler_is_an_error(tmp_path, capsys):
    import distributed  # noqa: F401  (imported before the clock: 5-10 s on a loaded machine)

    start = time.monotonic()
    assert run_cli(tmp_path, "--scheduler", f"tcp://127.0.0.1:{_free_port()}") == 2
    # it gives up after its connect timeout (distributed's own default waits 30 s)
    assert time.monotonic() - start < 3 * batch.CONNECT_TIMEOUT
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:" in err


def test_a_store_of_another_run_is_refused(tmp_path, capsys):
    assert run_cli(tmp_path, "--chunk", "500") == 0
    assert run_cli(tmp_path, "--chunk", "400") == 2
    assert "holds another run" in capsys.readouterr().err


def cloud_positions(page):
    """Positions ``(n, 3)`` of the meshcat point cloud of a page (the study test's helper)."""
    import umsgpack

    from cablekit.viz.static_html import read_embedded

    (scene,) = read_embedded(page)
    found = []
    for command in scene.commands:
        data = umsgpack.unpackb(command)
        if data["type"] == "set_object" and data["object"]["object"]["type"] == "Points":
            array = data["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
            found.append(np.frombuffer(array.data, np.float32).reshape(-1, 3))
    assert len(found) == 1
    return found[0]


def test_cloud_writes_one_point_per_pose(tmp_path, capsys):
    assert run_cli(tmp_path, "--chunk", "300", "--cloud") == 0
    poses = np.asarray(store(tmp_path)["poses"][:])
    points = cloud_positions((tmp_path / "workspace_cloud.html").read_text())
    np.testing.assert_allclose(points, poses[:, :3], atol=1e-6)
    assert "workspace_cloud.html" in capsys.readouterr().out


def test_cloud_subsamples_a_large_grid_and_says_so(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(pictures, "MAX_CLOUD_POINTS", 100)
    monkeypatch.setattr(zstore, "READ_BLOCK", 300)  # read 256 poses at a time: 256 % 9 != 0
    assert run_cli(tmp_path, "--chunk", "128", "--cloud") == 0
    poses = np.asarray(store(tmp_path)["poses"][:])
    stride = 9  # ceil(825 / 100)
    points = cloud_positions((tmp_path / "workspace_cloud.html").read_text())
    np.testing.assert_allclose(points, poses[::stride, :3], atol=1e-6)
    assert len(points) == 92 <= 100
    page = (tmp_path / "workspace_cloud.html").read_text()
    assert "every 9-th of 825 poses" in page
    assert "every 9-th pose of 825" in capsys.readouterr().out
