"""The backend-neutral scene: what is drawn of each kind of robot, without meshcat."""

import sys

import numpy as np

import cablekit
from cablekit.viz.parts import robot_kind, scene_parts


def test_each_kind_of_robot_gets_its_parts(cdpr, arm):
    ur5 = cablekit.load_robot(cablekit.robots.example_robot_urdf("ur5"))
    assert [robot_kind(r) for r in (cdpr, arm, ur5)] == ["platform", "arm", "serial"]
    platform = scene_parts(cdpr, cdpr.neutral()[None], None, None)
    paths = {p.path.split("/")[0] for p in platform.parts}
    assert {"anchors", "posts", "platform", "attachments", "cables"} <= paths
    frustum = next(p for p in platform.parts if p.path == "platform").shape
    height, top, bottom = frustum.size
    assert frustum.kind == "cylinder" and height == 4.0  # attachments at z = -2 and +2 m
    assert abs(top - 4.98) < 0.01 and abs(bottom - 4.98) < 0.01  # the 5 m attachment circle
    assert platform.scale is not None
    drawn = scene_parts(arm, np.zeros((3, arm.nq)), None, None)
    assert {"discs", "links", "ujoints", "tool", "cables"} <= {
        p.path.split("/")[0] for p in drawn.parts
    }
    skeleton = scene_parts(ur5, ur5.neutral()[None], None, None)
    assert {p.path.split("/")[0] for p in skeleton.parts} == {"links", "joints"}
    for scene in (platform, drawn, skeleton):
        for part in scene.parts:
            n = len(part.position)
            assert part.quaternion.shape == (n, 4) and part.scale.shape == (n, 3)
            assert np.isfinite(part.position).all()
            assert np.allclose(np.linalg.norm(part.quaternion, axis=1), 1.0)


def test_the_scene_needs_no_backend(tmp_path):
    """Building the parts imports no drawing library: a second backend reuses them as they are."""
    import subprocess

    code = (
        "import sys, cablekit; from cablekit.viz.parts import scene_parts; "
        "r = cablekit.load_robot('cdpr6'); s = scene_parts(r, r.neutral()[None], None, None); "
        "print(len(s.parts), 'meshcat.geometry' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    count, imported = out.stdout.split()
    assert int(count) > 20 and imported == "False", out.stderr
