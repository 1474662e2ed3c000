"""The committed URDF files and specs are exactly the generator's output and load everywhere."""

from pathlib import Path

import pinocchio as pin
import pytest
import yourdfpy

from cablekit.robots import BUNDLED_ROBOTS, bundled_spec_path, bundled_urdf_path
from cablekit.robots.generate import generated_files, main

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("path", sorted(generated_files(ROOT)), ids=lambda p: p.name)
def test_committed_file_equals_generator_output(path: Path) -> None:
    assert path.is_file(), f"{path} missing: run `make urdf`"
    assert path.read_text() == generated_files(ROOT)[path]


def test_check_mode_reports_stale_files(tmp_path: Path) -> None:
    assert main(["--root", str(ROOT), "--check"]) == 0
    assert main(["--root", str(tmp_path), "--check"]) == 1
    assert main(["--root", str(tmp_path)]) == 0
    assert main(["--root", str(tmp_path), "--check"]) == 0


@pytest.mark.parametrize("name", BUNDLED_ROBOTS)
def test_bundled_urdf_loads_in_pinocchio_and_yourdfpy(name: str) -> None:
    path = bundled_urdf_path(name)
    model = pin.buildModelFromUrdf(str(path))
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False)
    movable = [j for j in urdf.robot.joints if j.type != "fixed"]
    assert model.nq == len(movable) == len(urdf.actuated_joint_names)
    assert [j.name for j in movable] == list(model.names)[1:]
    # Same frames seen by both parsers: every URDF link is a Pinocchio body frame.
    body_frames = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    assert {link.name for link in urdf.robot.links} <= body_frames | {"ground", "base"}
    assert bundled_spec_path(name).is_file()


def test_arm_carries_twelve_holes_per_disc() -> None:
    model = pin.buildModelFromUrdf(str(bundled_urdf_path("arm8")))
    names = {f.name for f in model.frames}
    for k in range(1, 5):
        for side in ("prox", "dist"):
            assert f"j{k}_{side}" in names
            assert all(f"j{k}_{side}_h{i:02d}" in names for i in range(12))
    assert not any(n.startswith("j5_") or n.endswith("_h12") for n in names)
