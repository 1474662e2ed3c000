"""meshcat scenes: geometry drawn where the robot is, colours, framing, recorder, server."""

import math

import meshcat.geometry as mg
import numpy as np
import pytest
import umsgpack

import cablekit
from cablekit.viz import MeshcatViewer, SceneRecorder, TensionColorScale, fit_camera
from cablekit.viz.cable_state import heavy_cables
from cablekit.viz.colors import INFEASIBLE_COLOR, nice_ceiling
from cablekit.viz.framing import view_direction
from cablekit.viz.scenes import arm_scene, platform_scene, seed_circle, urdf_scene
from cablekit.viz.static_html import read_embedded


def decoded(viewer: MeshcatViewer) -> list[dict]:
    return [umsgpack.unpackb(c) for c in viewer.recorder.commands()]


def transforms(viewer: MeshcatViewer, prefix: str) -> dict[str, np.ndarray]:
    out = {}
    for cmd in decoded(viewer):
        if cmd["type"] == "set_transform" and cmd["path"].startswith(prefix):
            out[cmd["path"]] = np.array(cmd["matrix"], dtype=float).reshape(4, 4).T
    return out


def objects(viewer: MeshcatViewer, prefix: str) -> dict[str, dict]:
    return {
        c["path"]: c["object"]
        for c in decoded(viewer)
        if c["type"] == "set_object" and c["path"].startswith(prefix)
    }


def segment_ends(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ends of a unit-height y-axis cylinder placed by ``matrix``."""
    centre, axis = matrix[:3, 3], matrix[:3, 1]
    return centre - 0.5 * axis, centre + 0.5 * axis


# -- colour scale --------------------------------------------------------


def test_colour_scale_ends_middle_and_negative() -> None:
    scale = TensionColorScale(0.0, 100.0)
    rgb = scale.rgb([0.0, 100.0, 250.0, -1.0])
    np.testing.assert_allclose(rgb[0], (0.2670, 0.0049, 0.3294))
    np.testing.assert_allclose(rgb[1], (0.9932, 0.9062, 0.1439))
    np.testing.assert_allclose(rgb[2], rgb[1])  # clipped
    np.testing.assert_allclose(rgb[3], INFEASIBLE_COLOR)
    assert scale.hex([100.0])[0] == (253 << 16) | (231 << 8) | 37
    assert [nice_ceiling(v) for v in (0.7, 1.0, 13.0, 17236.0, 4300.0)] == [
        1.0, 1.0, 20.0, 20000.0, 5000.0,
    ]  # fmt: skip
    assert TensionColorScale.for_tensions([3.0, 17236.0]) == (0.0, 20000.0)


# -- framing ---------------------------------------------------------------


@pytest.mark.parametrize("scale", [0.4, 500.0])
def test_fit_camera_sees_every_point_and_is_tight(scale: float) -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1, 1, (200, 3)) * scale * np.array([1.0, 0.5, 0.3]) + scale
    fov, aspect = 45.0, 4 / 3
    cam = fit_camera(pts, azimuth=-60, elevation=25, fov=fov, aspect=aspect, margin=1.0)
    back = view_direction(-60, 25)
    np.testing.assert_allclose(
        (cam.position - cam.target) / np.linalg.norm(cam.position - cam.target), back
    )
    right = np.cross(-back, [0, 0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -back)
    rel = pts - cam.position
    depth = rel @ -back
    u = np.abs(rel @ right) / depth / (math.tan(math.radians(fov / 2)) * aspect)
    v = np.abs(rel @ up) / depth / math.tan(math.radians(fov / 2))
    edge = np.maximum(u, v)
    assert edge.max() == pytest.approx(1.0, abs=1e-9)  # the farthest point touches the edge
    assert cam.near < depth.min() and cam.far > depth.max()


def test_fit_camera_rejects_bad_input() -> None:
    with pytest.raises(cablekit.ViewerError, match="no finite points"):
        fit_camera(np.full((3, 3), np.nan))
    with pytest.raises(cablekit.ViewerError, match="elevation = 90"):
        fit_camera(np.zeros((2, 3)), elevation=90)


# -- recorder ----------------------------------------------------------------


def test_recorder_keeps_the_tree_like_the_meshcat_server() -> None:
    import meshcat

    rec = SceneRecorder()
    vis = meshcat.Visualizer(window=rec)
    vis["a/b"].set_object(mg.Box([1, 1, 1]))
    vis["a/b"].set_property("visible", False)
    vis["a/b"].set_object(mg.Sphere(1.0))  # replaces the box and drops its properties
    vis["a/b"].set_transform(np.eye(4))
    vis["a/c"].set_object(mg.Box([1, 2, 3]))
    vis["a/c"].delete()
    cmds = [umsgpack.unpackb(c) for c in rec.commands()]
    assert [(c["type"], c["path"]) for c in cmds] == [
        ("set_object", "/meshcat/a/b"),
        ("set_transform", "/meshcat/a/b"),
    ]
    assert cmds[0]["object"]["geometries"][0]["type"] == "SphereGeometry"


# -- robots ------------------------------------------------------------------


def test_cdpr6_scene_frustum_anchors_and_sagging_catenaries() -> None:
    robot = cablekit.load_robot("cdpr6")
    q = seed_circle(3).q[0]
    drawing = heavy_cables(robot, q[None])
    assert drawing.model == "catenary"
    with platform_scene(robot, q) as viewer:
        objs = objects(viewer, "/meshcat/cdpr6/platform")
        geom = objs["/meshcat/cdpr6/platform"]["geometries"][0]
        assert geom["type"] == "CylinderGeometry"
        assert (geom["radiusTop"], geom["radiusBottom"], geom["height"]) == pytest.approx(
            (5, 5, 4), rel=0.01
        )
        tf = transforms(viewer, "/meshcat/cdpr6/")
        anchor = tf["/meshcat/cdpr6/anchors/anchor_4"][:3, 3]
        np.testing.assert_allclose(anchor, (250, 0, 210), atol=1e-9)
        for c, name in enumerate(robot.cable_names):
            segs = sorted(p for p in tf if p.startswith(f"/meshcat/cdpr6/cables/{name}/"))
            assert len(segs) == 15
            ends = [segment_ends(tf[p]) for p in segs]
            np.testing.assert_allclose(ends[0][0], drawing.points[c][0, 0], atol=1e-3)
            np.testing.assert_allclose(ends[-1][1], drawing.points[c][0, -1], atol=1e-3)
            np.testing.assert_allclose(ends[-1][1], robot.route_points(q)[c][-1], atol=1e-3)
        # cable 1 (a few kN over ~250 m) sags metres below its chord
        mid = 0.5 * (
            segment_ends(tf["/meshcat/cdpr6/cables/c1/s07"])[0]
            + segment_ends(tf["/meshcat/cdpr6/cables/c1/s07"])[1]
        )
        a, b = robot.route_points(q)[0]
        chord = a + (b - a) * np.dot(mid - a, b - a) / np.dot(b - a, b - a)
        assert chord[2] - mid[2] > 5.0
        legend = viewer.legend_html()
        assert "cable tension [N]" in legend and "20000" in legend
        assert viewer.camera is not None and viewer.camera.extent == pytest.approx(500.0, rel=0.05)


def test_cable_colours_follow_the_documented_scale() -> None:
    robot = cablekit.load_robot("cdpr6")
    q = robot.neutral()
    tensions = np.array([1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0])
    with MeshcatViewer() as viewer:
        viewer.show(robot, q, tensions=tensions)  # straight routes: one segment each
        objs = objects(viewer, "/meshcat/cdpr6/cables/")
        scale = TensionColorScale(0.0, 10000.0)
        for name, t in zip(robot.cable_names, tensions):
            material = objs[f"/meshcat/cdpr6/cables/{name}/s00"]["materials"][0]
            assert material["color"] == scale.hex([t])[0]


def test_arm8_scene_discs_joints_and_cables_through_the_holes() -> None:
    robot = cablekit.load_robot("arm8")
    q = np.array([0.3, 0.2, -0.2, 0.3, 0.2, 0.1, -0.3, 0.2])
    with arm_scene(q, robot=robot) as viewer:
        tf = transforms(viewer, "/meshcat/arm8/")
        assert sum(p.startswith("/meshcat/arm8/discs/") for p in tf) == 8
        assert sum(p.endswith("_centre") for p in tf) == 8
        routes = robot.route_points(q)
        for c, name in enumerate(robot.cable_names):
            segs = sorted(p for p in tf if p.startswith(f"/meshcat/arm8/cables/{name}/"))
            assert len(segs) == len(routes[c]) - 1
            for k, p in enumerate(segs):
                a, b = segment_ends(tf[p])
                np.testing.assert_allclose(a, routes[c][k], atol=1e-9)
                np.testing.assert_allclose(b, routes[c][k + 1], atol=1e-9)
        disc = tf["/meshcat/arm8/discs/j3_dist"]
        np.testing.assert_allclose(disc[:3, 3], robot.frame_position(q, "j3_dist"), atol=1e-12)
        normal = disc[:3, 1] / np.linalg.norm(disc[:3, 1])
        np.testing.assert_allclose(
            normal, robot.frame_placement(q, "j3_dist").rotation[:, 0], atol=1e-9
        )


def test_animation_tracks_follow_the_trajectory() -> None:
    robot = cablekit.load_robot("cdpr6")
    circle = seed_circle(5)
    with platform_scene(robot, trajectory=circle, speed=2.0) as viewer:
        anim = [c for c in decoded(viewer) if c["type"] == "set_animation"]
        assert len(anim) == 1
        clips = {a["path"]: a["clip"] for a in anim[0]["animations"]}
        platform = clips["/meshcat/cdpr6/platform"]
        position = next(t for t in platform["tracks"] if t["name"] == ".position")
        times = [k["time"] for k in position["keys"]]
        np.testing.assert_allclose(times, circle.t / 2.0 * 30.0)
        got = np.array([k["value"] for k in position["keys"]])
        np.testing.assert_allclose(got[:, :2], circle.q[:, :2], atol=1e-9)
        seg = clips["/meshcat/cdpr6/cables/c1/s03"]
        assert {t["name"] for t in seg["tracks"]} == {".position", ".quaternion", ".scale"}
        colour = clips["/meshcat/cdpr6/cables/c1/s03/<object>"]["tracks"][0]
        assert colour["name"] == ".material.color" and colour["type"] == "color"
        assert anim[0]["options"]["repetitions"] > 1


def test_animate_rejects_bad_times_and_tensions() -> None:
    robot = cablekit.load_robot("arm8")
    qs = np.zeros((3, 8))
    with MeshcatViewer() as viewer:
        with pytest.raises(cablekit.ViewerError, match="finite increasing"):
            viewer.animate(robot, [0.0, 0.0, 1.0], qs)
        with pytest.raises(cablekit.ViewerError, match=r"valid: \(3, 12\)"):
            viewer.animate(robot, [0.0, 1.0, 2.0], qs, tensions=np.ones((3, 5)))


def test_urdf_scene_through_pinocchio_meshcat_visualizer() -> None:
    with urdf_scene("ur5", meshes="collision") as viewer:
        objs = objects(viewer, "/meshcat/")
        meshes = [p for p in objs if "/visuals/" in p]
        assert len(meshes) >= 6
        assert viewer.camera is not None and 0.5 < viewer.camera.extent < 3.0


def test_static_html_round_trip_and_camera_nodes() -> None:
    robot = cablekit.load_robot("cogiro8")
    with platform_scene(robot) as viewer:
        page = viewer.static_html()
        assert page.count("cablekitShowScene(") == 2  # definition and one call
        (scene,) = read_embedded(page)
        assert scene.commands == tuple(viewer.recorder.commands())
        cmds = decoded(viewer)
        root = next(c for c in cmds if c["type"] == "set_transform" and c["path"] == "/")
        matrix = np.array(root["matrix"]).reshape(4, 4).T
        assert viewer.camera is not None
        # the scene root maps the camera target to the origin (meshcat orbits the origin)
        np.testing.assert_allclose(
            matrix @ np.append(viewer.camera.target, 1.0), [0, 0, 0, 1], atol=1e-5
        )
        props = {
            c["property"]: c["value"]
            for c in cmds
            if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"
        }
        assert props["far"] > props["near"] > 0 and props["fov"] == 45.0


def test_live_server_is_stopped_by_close() -> None:
    viewer = MeshcatViewer(serve=True)
    proc = viewer.server_process
    try:
        assert proc.poll() is None and viewer.url.startswith("http://")
        viewer.show(cablekit.load_robot("arm8"), np.zeros(8))
        assert "cablekitShowScene" in viewer.static_html()
    finally:
        viewer.close()
    assert proc.poll() is not None
    viewer.close()  # idempotent


def test_arm_stiffness_map_csv_gives_configurations_and_tensions(tmp_path) -> None:
    from cablekit.viz.scenes import read_trajectory_csv

    robot = cablekit.load_robot("arm8")
    header = ["N", "cx", *[f"q{i}" for i in range(1, 9)], "k_z", *[f"t{i}" for i in range(1, 13)]]
    rows = [
        [str(n), "0.2", *[str(0.01 * n * i) for i in range(1, 9)], "5", *["20"] * 12]
        for n in (1, 2, 3)
    ]
    path = tmp_path / "arm_stiffness_map.csv"
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n")
    tr = read_trajectory_csv(path, robot)
    np.testing.assert_allclose(tr.t, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(tr.q[2], 0.03 * np.arange(1, 9))
    assert tr.tensions is not None and tr.tensions.shape == (3, 12)
    with arm_scene(trajectory=tr, robot=robot) as viewer:
        assert viewer.legend_html().count("20") >= 1
