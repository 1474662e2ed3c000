"""Real-browser check: headless Chromium renders the scenes and the report.

Needs Debian's ``chromium``; when it is missing the test installs it with
apt (as root), or skips saying why.
"""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import cablekit
from cablekit.cli import main
from cablekit.viz import MeshcatViewer
from cablekit.viz.scenes import arm_scene, platform_scene, seed_circle

WINDOW = (1024, 768)


def find_chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        pytest.skip("chromium is not installed and apt-get as root is unavailable")
    try:
        for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "chromium"]):
            subprocess.run(cmd, check=True, capture_output=True, timeout=600)
    except (subprocess.SubprocessError, OSError) as exc:
        pytest.skip(f"could not install chromium with apt: {exc}")
    path = shutil.which("chromium")
    if path is None:
        pytest.skip("apt-get installed no chromium binary")
    return path


@pytest.fixture(scope="module")
def chromium() -> str:
    return find_chromium()


def screenshot(chromium: str, page: Path, png: Path, size: tuple[int, int] = WINDOW) -> np.ndarray:
    profile = png.with_suffix(".profile")
    cmd = [
        chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", f"--user-data-dir={profile}", f"--screenshot={png}",
        f"--window-size={size[0]},{size[1]}", "--virtual-time-budget=2000",
        page.resolve().as_uri(),
    ]  # fmt: skip
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert png.is_file(), f"no screenshot of {page.name}: {result.stderr[-2000:]}"
    return np.asarray(Image.open(png).convert("RGB"), dtype=float)


def drawn(image: np.ndarray, empty: np.ndarray) -> tuple[float, float, float]:
    """Fraction of pixels that differ from the empty scene, and the changed box's size."""
    changed = np.abs(image - empty).sum(axis=2) > 40
    changed[:30, -260:] = False  # meshcat's "Open Controls" button
    changed[-100:, :320] = False  # the legend
    rows, cols = np.nonzero(changed)
    if not len(rows):
        return 0.0, 0.0, 0.0
    height = (rows.max() - rows.min()) / image.shape[0]
    width = (cols.max() - cols.min()) / image.shape[1]
    return float(changed.mean()), float(width), float(height)


def test_scenes_and_report_render_in_chromium(chromium: str, tmp_path: Path) -> None:
    robot = cablekit.load_robot("cdpr6")
    scenes = {
        "empty": MeshcatViewer(title="empty"),
        "cdpr6": platform_scene(robot, seed_circle(3).q[0]),
        "arm8": arm_scene((0.3, 0.2, -0.2, 0.3, 0.2, 0.1, -0.3, 0.2)),
    }
    images = {}
    for name, viewer in scenes.items():
        for helper in ("/Grid", "/Axes"):  # compare the robot alone with the empty scene
            viewer.vis[helper].set_property("visible", False)
        with viewer:
            page = viewer.save_html(tmp_path / f"{name}.html")
        images[name] = screenshot(chromium, page, tmp_path / f"{name}.png")
    empty = images.pop("empty")
    assert empty.std() > 1.0  # the page drew its background and grid
    for name, image in images.items():
        fraction, width, height = drawn(image, empty)
        assert fraction > 0.005, f"{name}: only {fraction:.2%} of the pixels changed"
        # framed: the robot spans most of the view in at least one direction
        assert max(width, height) > 0.6, f"{name}: drawing spans {width:.0%} x {height:.0%}"
    code = main(["reproduce", "scenes", "--out", str(tmp_path / "out")])
    assert code == 0
    report = screenshot(
        chromium, tmp_path / "out" / "report.html", tmp_path / "report.png", (1000, 1400)
    )
    assert report.std() > 10.0
