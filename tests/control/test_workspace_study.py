"""Study ``workspace``: its files, and its numbers against a direct evaluation.

The grids are rebuilt here from the boxes and steps with ``np.meshgrid``
(not the study's :func:`plan_grid`), evaluated with
:func:`cablekit.control.workspace.evaluate`, and compared with the CSV and
JSON the study wrote.

Sag and the tolerance on "sag shrinks the workspace": the straight and the
catenary feasible sets are not nested (a sagging cable's end force turns, so
a pose can be feasible with sag only). A cable of unit weight w and chord L
hangs its weight w L between its two ends; to first order the catenary's
platform-end force is the straight one shifted by at most w L (and its
moment by w L |r| about the platform origin, r the attachment's lever arm),
so the available wrench set moves by at most ``B = sum_i w_i L_i (1 + |r_i|)``
[N, N m]. A pose gained with sag therefore has a straight margin >= -B, and
the catenary fraction is at most the straight fraction plus the fraction of
poses whose straight margin lies in [-B, 0). For cogiro8 (0.1 N/m, B ~ 15 N)
that band is ~2 % of the grid; for cdpr6 (3.7 N/m over ~300 m, B ~ 40 kN) it
is most of the grid, so there the per-pose bound is the real check.
"""

import json
import math

import numpy as np
import pytest
import umsgpack

import cablekit
from cablekit.control import workspace
from cablekit.io import read_table
from cablekit.reproduce import STUDIES
from cablekit.reproduce import workspace as study
from cablekit.viz import INFEASIBLE_COLOR
from cablekit.viz.static_html import read_embedded

MODELS = ("straight", "catenary")


def grid_poses(robot, case):
    """Poses of the case's box and step, x fastest, z slowest (an independent construction)."""
    x0, x1, y0, y1, z0, z1 = case.box
    axes = [np.arange(lo, hi + 1e-9 * case.step, case.step) for lo, hi in ((x0, x1), (y0, y1), (z0, z1))]  # fmt: skip
    Z, Y, X = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    q = np.tile(robot.neutral(), (X.size, 1))
    q[:, :3] = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    names = robot.joint_names
    for joint, value in zip(("roll", "pitch", "yaw"), case.rpy):
        q[:, names.index(joint)] = value
    return q, (len(axes[2]), len(axes[1]), len(axes[0]))


def cloud_points(page):
    """Positions ``(n, 3)`` and colours ``(n, 3)`` of the meshcat point cloud of a page."""
    (scene,) = read_embedded(page)
    clouds = []
    for command in scene.commands:
        data = umsgpack.unpackb(command)
        if data["type"] == "set_object" and data["object"]["object"]["type"] == "Points":
            attributes = data["object"]["geometries"][0]["data"]["attributes"]
            clouds.append(
                [np.frombuffer(attributes[k]["array"].data, np.float32).reshape(-1, 3)
                 for k in ("position", "color")]
            )  # fmt: skip
    assert len(clouds) == 1
    return clouds[0]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    path = tmp_path_factory.mktemp("workspace_study")
    study.run(path, plots=True)
    return path


@pytest.fixture(scope="module")
def direct():
    """Per robot: the robot, the poses, the grid shape and both models' results."""
    out = {}
    for case in study.CASES:
        robot = cablekit.load_robot(case.robot)
        q, shape = grid_poses(robot, case)
        res = {m: workspace.evaluate(robot, q, cable_model=m) for m in MODELS}
        out[case.robot] = (robot, q, shape, res)
    return out


def test_the_study_is_registered_before_the_scenes():
    names = list(STUDIES)
    assert names.index("workspace") < names.index("scenes")
    assert STUDIES["workspace"].module == "cablekit.reproduce.workspace"


def test_the_study_writes_its_files(out):
    names = {p.name for p in out.iterdir()}
    assert {
        "workspace_cogiro8.csv", "workspace_cdpr6.csv", "workspace_summary.json",
        "workspace_cogiro8.png", "workspace_cdpr6.png", "workspace_cloud_cogiro8.html",
    } <= names  # fmt: skip
    assert not any(n.endswith(".part") for n in names)


def test_the_json_numbers_equal_a_direct_evaluation_on_the_same_grid(out, direct):
    summary = json.loads((out / "workspace_summary.json").read_text())
    for case in study.CASES:
        robot, q, shape, res = direct[case.robot]
        got = summary[case.robot]
        assert got["poses"] == len(q) and got["grid_shape_zyx"] == list(shape)
        for model in MODELS:
            r, m = res[model], got[model]
            assert 0.0 <= m["fraction_feasible"] <= 1.0
            assert m["feasible"] == int(r.feasible.sum())
            assert m["fraction_feasible"] == r.feasible.mean()
            assert m["volume_m3"] == pytest.approx(r.feasible.sum() * case.step**3, rel=1e-15)
            assert m["margin_N"]["min"] == np.nanmin(r.margin)
            assert m["margin_N"]["max"] == np.nanmax(r.margin)
            assert m["margin_N"]["computed"] == int(np.isfinite(r.margin).sum())
        s, c = res["straight"].feasible, res["catenary"].feasible
        assert got["volume_shrink"] == pytest.approx(1.0 - c.sum() / s.sum(), rel=1e-15)
        assert got["gained_with_sag"] == int((c & ~s).sum())
        assert got["lost_with_sag"] == int((s & ~c).sum())
        assert 0.0 < got["straight"]["fraction_feasible"] < 1.0  # the box shows the boundary


def test_the_csv_rows_equal_the_direct_evaluation(out, direct):
    for case in study.CASES:
        robot, q, _, res = direct[case.robot]
        table = read_table(out / f"workspace_{case.robot}.csv")
        assert table.columns[:3] == ("x", "y", "z")
        np.testing.assert_array_equal(table.data[:, :3], q[:, :3])
        for model in MODELS:
            r = res[model]
            np.testing.assert_array_equal(table.column(f"feasible_{model}"), r.feasible)
            np.testing.assert_array_equal(table.column(f"margin_{model}"), r.margin)
            np.testing.assert_array_equal(table.column(f"limiting_{model}"), r.limiting_cable)
            np.testing.assert_array_equal(table.column(f"status_{model}"), r.status)


def test_sag_shrinks_the_workspace_within_the_cable_weight_bound(direct):
    for name, (robot, q, _, res) in direct.items():
        geo = robot.platform_geometry(q, jacobian=False)
        chord = np.linalg.norm(geo.anchor - geo.attach, axis=-1)
        lever = np.linalg.norm(geo.attach - q[:, None, :3], axis=-1)
        weight = np.array([c.unit_weight for c in robot.cables])
        bound = (weight * chord * (1.0 + lever)).sum(axis=1)  # B [N, N m] (module docstring)
        s, c = res["straight"], res["catenary"]
        gained = c.feasible & ~s.feasible
        assert (s.margin[gained] >= -bound[gained]).all(), name
        band = ((s.margin < 0) & (s.margin >= -bound)).mean()
        assert c.feasible.mean() <= s.feasible.mean() + band, name
    # the light-cable robot: the band is small, and the sets nearly equal
    robot, q, _, res = direct["cogiro8"]
    assert abs(res["catenary"].feasible.mean() - res["straight"].feasible.mean()) < 0.01


def test_the_cloud_page_holds_one_point_per_pose_coloured_by_margin(out, direct):
    robot, q, _, res = direct["cogiro8"]
    position, color = cloud_points((out / "workspace_cloud_cogiro8.html").read_text())
    assert position.shape == (len(q), 3)
    np.testing.assert_allclose(position, q[:, :3], atol=1e-6)
    outside = res["straight"].margin < 0
    red = np.array(INFEASIBLE_COLOR, dtype=np.float32)
    np.testing.assert_array_equal((color == red).all(axis=1), outside)


def test_the_study_without_plots_writes_the_tables_only(tmp_path):
    text = study.run(tmp_path, plots=False)
    assert "sag shrinks the feasible volume" in text
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {"workspace_cogiro8.csv", "workspace_cdpr6.csv", "workspace_summary.json"}
    summary = json.loads((tmp_path / "workspace_summary.json").read_text())
    assert math.isfinite(summary["cdpr6"]["volume_shrink"])
