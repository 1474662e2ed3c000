"""arm8 against an independent plain-numpy re-derivation of its geometry."""

import numpy as np
import pytest
from numerics import EPS, ULPS

import cablekit

L, H, R = 0.104, 0.020, 0.018
AXES = [("z", "y"), ("y", "z"), ("z", "y"), ("y", "z")]  # yaw-pitch-pitch-yaw


def rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return {
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def reference_holes(q: np.ndarray) -> dict[tuple[int, str, int], np.ndarray]:
    """World position of hole ``idx`` on the prox/dist disc of joint k."""
    holes = {}
    r_prev, centre = np.eye(3), np.zeros(3)
    for k in range(1, 5):
        a1, a2 = AXES[k - 1]
        r_k = r_prev @ rot(a1, q[2 * k - 2]) @ rot(a2, q[2 * k - 1])
        for side, rb, sign in (("prox", r_prev, -1.0), ("dist", r_k, 1.0)):
            disc = centre + sign * H * rb[:, 0]
            for idx in range(12):
                beta = np.radians(30.0 * idx)
                holes[(k, side, idx)] = disc + R * (
                    np.cos(beta) * rb[:, 1] + np.sin(beta) * rb[:, 2]
                )
        centre = centre + L * r_k[:, 0]
        r_prev = r_k
    holes[(0, "tool", 0)] = centre
    return holes


def reference_lengths(q: np.ndarray) -> np.ndarray:
    holes = reference_holes(q)
    out = []
    for k in range(1, 5):
        for j in range(3):
            idx = (k - 1) + 4 * j
            pts = [holes[(n, side, idx)] for n in range(1, k + 1) for side in ("prox", "dist")]
            out.append(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])))
    return np.array(out)


@pytest.fixture(scope="module")
def arm() -> cablekit.CableRobot:
    return cablekit.load_robot("arm8")


@pytest.fixture(scope="module")
def random_q() -> np.ndarray:
    return np.random.default_rng(7).uniform(-0.6109, 0.6109, size=(20, 8))


def test_tool_at_rest(arm: cablekit.CableRobot) -> None:
    placement = arm.frame_placement(np.zeros(8), "tool")
    np.testing.assert_allclose(placement.translation, [0.416, 0, 0], atol=1e-15)
    np.testing.assert_allclose(placement.rotation, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(arm.frame_position(np.zeros(8), "elbow"), [0.208, 0, 0], atol=1e-15)


def test_joint_order_and_limits(arm: cablekit.CableRobot) -> None:
    assert arm.joint_names == [
        "m1_yaw", "m1_pitch", "m2_pitch", "m2_yaw", "m3_yaw", "m3_pitch", "m4_pitch", "m4_yaw",
    ]  # fmt: skip
    np.testing.assert_allclose(arm.model.upperPositionLimit, 0.6109)
    np.testing.assert_allclose(arm.model.lowerPositionLimit, -0.6109)
    assert arm.cable_names == [f"m{k}_c{j}" for k in range(1, 5) for j in range(3)]
    assert arm.gravity == 9.81
    masses = [arm.model.inertias[j].mass for j in range(1, arm.model.njoints)]
    np.testing.assert_allclose(sorted(masses)[-4:], 0.118)
    assert sum(masses) == pytest.approx(4 * 0.118)


def test_lengths_at_rest(arm: cablekit.CableRobot) -> None:
    expected = np.repeat([0.040, 0.144, 0.248, 0.352], 3)
    np.testing.assert_allclose(arm.cable_lengths(np.zeros(8)), expected, atol=1e-15)


def test_holes_and_tool_match_reference(arm: cablekit.CableRobot, random_q: np.ndarray) -> None:
    for q in random_q:
        ref = reference_holes(q)
        np.testing.assert_allclose(arm.frame_position(q, "tool"), ref[(0, "tool", 0)], atol=1e-12)
        for (k, side, idx), p in ref.items():
            if k:
                got = arm.frame_position(q, f"j{k}_{side}_h{idx:02d}")
                np.testing.assert_allclose(got, p, atol=1e-12)


def test_route_points_follow_spec(arm: cablekit.CableRobot, random_q: np.ndarray) -> None:
    q = random_q[0]
    ref = reference_holes(q)
    points = arm.route_points(q)
    assert [len(p) for p in points] == [2] * 3 + [4] * 3 + [6] * 3 + [8] * 3
    np.testing.assert_allclose(points[4][-1], ref[(2, "dist", 1 + 4)], atol=1e-12)


def test_lengths_match_reference(arm: cablekit.CableRobot, random_q: np.ndarray) -> None:
    batched = arm.cable_lengths(random_q)
    assert batched.shape == (20, 12)
    for q, got in zip(random_q, batched):
        np.testing.assert_allclose(got, reference_lengths(q), atol=1e-12)


def test_jacobian_matches_finite_differences(
    arm: cablekit.CableRobot, random_q: np.ndarray
) -> None:
    jac = arm.cable_jacobian(random_q)
    assert jac.shape == (20, 12, 8)
    eps = 1e-6
    for q, j in zip(random_q, jac):
        fd = np.empty((12, 8))
        for i in range(8):
            dq = np.zeros(8)
            dq[i] = eps
            fd[:, i] = (reference_lengths(q + dq) - reference_lengths(q - dq)) / (2 * eps)
        np.testing.assert_allclose(j, fd, atol=1e-7)


def test_single_and_batched_agree(arm: cablekit.CableRobot, random_q: np.ndarray) -> None:
    # the same values up to the summation order of a matrix product whose shape has the
    # batch in it (BLAS picks its kernel by shape): 64 ulps of the 0.35 m cables
    atol = ULPS * EPS * 0.5
    jac = arm.cable_jacobian(random_q)
    np.testing.assert_allclose(jac[3], arm.cable_jacobian(random_q[3]), rtol=0, atol=atol)
    lengths = arm.cable_lengths(random_q)
    np.testing.assert_allclose(lengths[5], arm.cable_lengths(random_q[5]), rtol=0, atol=atol)
