"""Draw cdpr6 with sagging catenary cables and write a self-contained HTML scene."""

import tempfile
from pathlib import Path

import cablekit
from cablekit.viz.cable_state import heavy_cables
from cablekit.viz.meshcat_scene import MeshcatViewer
from cablekit.viz.scenes import seed_circle


def main() -> None:
    robot = cablekit.load_robot("cdpr6")
    q = seed_circle(3).q[0]  # start of seed 000's circle
    cables = heavy_cables(robot, q[None])  # catenary inverse dynamics and shapes
    with MeshcatViewer(title="cdpr6, catenary cables") as viewer:
        viewer.show(
            robot, q, tensions=cables.tensions[0], cable_points=[p[0] for p in cables.points]
        )
        path = viewer.save_html(Path(tempfile.gettempdir()) / "cablekit_cdpr6.html")
    named = ", ".join(f"{n}={t:.0f} N" for n, t in zip(robot.cable_names, cables.tensions[0]))
    print(f"{cables.model} cables: {named}")
    print(f"open {path} in a browser")


if __name__ == "__main__":
    main()
