"""Study ``scenes``: meshcat scenes of every robot, written as ``scene_*.html``.

- ``scene_cdpr6.html``: cdpr6 at the start of the circle of Yan & Shang 2015, catenary cables;
- ``scene_cdpr6_platform.html``: the same, framed on the platform (its frustum);
- ``scene_cdpr6_circle.html``: cdpr6 along the whole circle (sagging cables animated);
- ``scene_cogiro8.html``: cogiro8 at rest;
- ``scene_arm8.html`` / ``scene_arm8_stiffness.html``: the arm, and the arm stepping
  through the 24 stiffness-map configurations of ``arm_stiffness_map.csv`` when
  the arm study wrote it (otherwise a sweep through its joint range);
- ``scene_ur5.html``: example-robot-data's UR5 through Pinocchio's MeshcatVisualizer.

Runs after the other studies so that it can use their output files.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cablekit.errors import CablekitError
from cablekit.robots import load_robot
from cablekit.viz.scenes import (
    Trajectory,
    arm_scene,
    platform_scene,
    read_trajectory_csv,
    seed_circle,
    urdf_scene,
)

DESCRIPTION = "meshcat scenes of every robot (static HTML)"

#: Configuration shown in the arm's static scene [rad].
ARM_POSE = (0.3, 0.2, -0.2, 0.3, 0.2, 0.1, -0.3, 0.2)


def _arm_sweep(samples: int = 24) -> Trajectory:
    """A smooth sweep through +-0.4 rad on every joint (when no stiffness map exists)."""
    t = np.arange(samples, dtype=float)
    phase = 2 * math.pi * t / samples
    q = 0.4 * np.stack([np.sin(phase + 0.7 * k) for k in range(8)], axis=1)
    return Trajectory(t, q)


def run(out: Path, plots: bool = True) -> str:
    """Write the scenes into ``out`` and return a summary."""
    if not plots:
        return "scenes skipped (--no-plots)"
    lines = []
    circle = seed_circle(61)
    cdpr = load_robot("cdpr6")
    close_up = platform_scene(cdpr, circle.q[0], title="cdpr6 platform close-up (frustum, t = 0)")
    centre = circle.q[0, :3]
    close_up.frame(azimuth=-60.0, elevation=20.0, around=[centre - 12.0, centre + 12.0])
    scenes = {
        "scene_cdpr6.html": platform_scene(cdpr, circle.q[0], title="cdpr6 at t = 0 of the circle"),
        "scene_cdpr6_platform.html": close_up,
        "scene_cdpr6_circle.html": platform_scene(
            cdpr, trajectory=circle, speed=4.0, title="cdpr6 along the seed circle (x4)"
        ),
        "scene_cogiro8.html": platform_scene("cogiro8", title="cogiro8 at rest"),
        "scene_arm8.html": arm_scene(ARM_POSE, title="arm8, static tensions"),
    }
    arm = load_robot("arm8")
    stiffness = out / "arm_stiffness_map.csv"
    if stiffness.is_file():
        try:
            trajectory = read_trajectory_csv(stiffness, arm)
            source = f"the {len(trajectory.t)} configurations of {stiffness.name}"
        except CablekitError as exc:
            trajectory, source = _arm_sweep(), f"a joint sweep ({stiffness.name} unusable: {exc})"
    else:
        trajectory, source = _arm_sweep(), "a joint sweep (no arm_stiffness_map.csv yet)"
    scenes["scene_arm8_stiffness.html"] = arm_scene(
        trajectory=trajectory, robot=arm, title=f"arm8 through {source}"
    )
    try:
        scenes["scene_ur5.html"] = urdf_scene("ur5", meshes="collision")
    except CablekitError as exc:
        lines.append(f"scene_ur5.html skipped: {exc}")
    for name, viewer in scenes.items():
        with viewer:
            path = viewer.save_html(out / name)
        lines.append(f"{name}: {viewer.title} ({path.stat().st_size / 1e6:.1f} MB)")
    return "\n".join(lines)
