"""The chunked runner (:mod:`cablekit.control.batch`) and the workspace run in-process."""

import io
import warnings

import numpy as np
import pytest
import zarr

import cablekit
from cablekit.control import batch, workspace
from cablekit.control import workspace_study as study

#: A small cogiro8 grid: 15 x 11 x 5 = 825 poses with verdicts of both kinds.
BOX = (-7.0, 7.0, -5.0, 5.0, 0.5, 5.0)


def square(x, offset):
    return x * x + offset


def test_in_process_chunks_run_in_order():
    got = list(batch.run_chunks(square, [3, 1, 2], lambda k: (k, 10)))
    assert got == [(3, 19), (1, 11), (2, 14)]


def test_an_in_process_run_equals_the_serial_evaluation_and_resumes(tmp_path):
    robot = cablekit.load_robot("cogiro8")
    grid = study.plan_grid(robot, BOX, 1.0, None)
    seen = []
    stats = study.run_workspace("cogiro8", grid, tmp_path, chunk=128, in_process=True,
                                progress=seen.append)  # fmt: skip
    assert (stats.chunks, stats.computed) == (7, 7)
    assert [p.done for p in seen] == list(range(1, 8)) and seen[-1].items == 825
    group = zarr.open_group(str(tmp_path / study.STORE_NAME), mode="r")
    serial = workspace.evaluate(robot, grid.poses(0, grid.size))
    np.testing.assert_array_equal(group["feasible"][:], serial.feasible)
    np.testing.assert_array_equal(group["margin"][:], serial.margin)
    np.testing.assert_array_equal(group["poses"][:], grid.poses(0, grid.size))
    again = study.run_workspace("cogiro8", grid, tmp_path, chunk=128, in_process=True)
    assert again.computed == 0
    summary = study.summarize(group, grid, 1.0, stats)
    assert summary["poses"] == 825 and summary["volume_m3"] == serial.feasible.sum()


def test_the_progress_line_on_a_log_is_one_line_per_chunk():
    stream = io.StringIO()
    line = batch.ProgressLine(stream)
    line(batch.Progress(done=2, total=4, computed=1, items=500, elapsed=0.5))
    line.end()
    assert stream.getvalue() == "chunks 2/4  1e+03 poses/s  ETA 1 s\n"


def test_the_help_text_defaults_agree_with_the_library():
    from cablekit.commands import workspace as command
    from cablekit.viz import workspace as pictures

    defaults = (study.DEFAULT_TASKS, study.MIN_DEFAULT_CHUNK, study.DEFAULT_CHUNK)
    assert command._CHUNK_DEFAULTS == defaults
    assert command._MAX_CLOUD_POINTS == pictures.MAX_CLOUD_POINTS


@pytest.mark.parametrize(
    ("module", "name", "new"),
    [
        ("cablekit.commands.workspace", "plan_grid", study.plan_grid),
        ("cablekit.commands.workspace", "run_workspace", study.run_workspace),
        ("cablekit.commands.workspace", "QUIET_CLUSTER", batch.QUIET_CLUSTER),
        ("cablekit.commands.info", "robot_summary", None),
        ("cablekit.commands.worker_exit", "FreezeAtTeardown", None),
    ],
)
def test_the_old_names_warn_and_name_their_new_home(module, name, new):
    import importlib

    old = importlib.import_module(module)
    with pytest.warns(DeprecationWarning, match=f"{name} is deprecated; use cablekit"):
        value = getattr(old, name)
    if new is not None:
        assert value is new
    with warnings.catch_warnings(), pytest.raises(AttributeError):
        warnings.simplefilter("error")
        getattr(old, "no_such_name")
