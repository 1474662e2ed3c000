"""Cable-cable and cable-platform interference of a platform robot, batched over poses.

The cables are their straight chords (anchor to attachment; for sagging
cables a first check: the catenary hangs below its chord, within its sag).

- **cable-cable**: the smallest distance between two cables' segments
  (closest points of two segments, Ericson, *Real-Time Collision
  Detection*, 5.1.9), over every pair that does not share an end point;
  the cables interfere when it is below ``clearance``;
- **cable-platform**: a cable passes through the platform when its segment
  enters the interior of the convex hull of the platform's attachment
  points (Cyrus-Beck clipping against the hull's facets, which a rigid
  motion keeps). A flat platform (attachments in one plane) has no interior
  to enter.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import FloatArray
from cablekit.errors import ConfigurationError

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

__all__ = ["Interference", "interference"]


#: Points closer than this are one point (shared anchors or attachments) [m].
SHARED = 1e-9
#: A cable's piece inside the hull shorter than this fraction of the cable is a touch [-].
TOUCH = 1e-9


class Interference(NamedTuple):
    """Interference of the cables at each pose.

    Attributes:
        cable_distance: Smallest distance between two cables ``(n,)`` [m]
            (``inf`` with fewer than two cables to compare).
        closest_pair: The two cables at that distance ``(n, 2)`` (``-1`` without a pair).
        through_platform: ``(n, m)``: cable i passes through the platform's hull.
        clear: ``(n,)``: no two cables closer than the clearance and none through the platform.
    """

    cable_distance: FloatArray
    closest_pair: NDArray[np.int_]
    through_platform: NDArray[np.bool_]
    clear: NDArray[np.bool_]


def _segment_distance(p1: FloatArray, q1: FloatArray, p2: FloatArray, q2: FloatArray) -> FloatArray:
    """Distance between segments p1-q1 and p2-q2, elementwise over leading axes."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...k,...k", d1, d1)
    e = np.einsum("...k,...k", d2, d2)
    f = np.einsum("...k,...k", d2, r)
    c = np.einsum("...k,...k", d1, r)
    b = np.einsum("...k,...k", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-300 * np.maximum(a * e, 1.0), (b * f - c * e) / denom, 0.0)
        s = np.clip(s, 0.0, 1.0)
        t = (b * s + f) / np.where(e > 0, e, 1.0)
        # t outside [0, 1]: clamp it and recompute s for that t
        t_c = np.clip(t, 0.0, 1.0)
        s = np.where(t != t_c, np.clip((b * t_c - c) / np.where(a > 0, a, 1.0), 0.0, 1.0), s)
    closest = (p1 + s[..., None] * d1) - (p2 + t_c[..., None] * d2)
    return np.asarray(np.linalg.norm(closest, axis=-1))


def _hull_facets(points: FloatArray) -> NDArray[np.int_] | None:
    """Triangles (index triples) of the attachments' convex hull; ``None`` when flat."""
    from scipy.spatial import ConvexHull, QhullError

    centred = points - points.mean(axis=0)
    if len(points) < 4 or np.linalg.matrix_rank(centred, tol=1e-9 * np.abs(centred).max()) < 3:
        return None
    try:
        return np.asarray(ConvexHull(points).simplices, dtype=int)
    except QhullError:
        return None


def interference(robot: CableRobot, poses: ArrayLike, clearance: float = 0.0) -> Interference:
    """Cable-cable and cable-platform interference at ``poses`` (see the module docstring).

    Args:
        robot: A platform robot.
        poses: Configurations ``(n, nq)`` or ``(nq,)``.
        clearance: Smallest allowed distance between two cables [m] (>= 0).

    Raises:
        ConfigurationError: Not a platform robot, or a clearance that is not finite and >= 0.
    """
    if not robot.is_platform:
        raise ConfigurationError(f"{robot.name}: interference needs a platform robot")
    if not (np.isfinite(clearance) and clearance >= 0):
        raise ConfigurationError(f"clearance = {clearance!r} m; valid: finite and >= 0")
    qs = np.atleast_2d(np.asarray(poses, dtype=float))
    geo = robot.platform_geometry(qs, jacobian=False)
    anchor = np.broadcast_to(geo.anchor, geo.attach.shape)
    attach = geo.attach
    n, m = attach.shape[:2]
    pairs = [
        (i, j)
        for i, j in itertools.combinations(range(m), 2)
        if np.linalg.norm(geo.anchor[i] - geo.anchor[j]) > SHARED
        and np.abs(attach[:, i] - attach[:, j]).max(initial=np.inf) > SHARED
    ]
    if pairs:
        ii, jj = np.array(pairs).T
        dist = _segment_distance(anchor[:, ii], attach[:, ii], anchor[:, jj], attach[:, jj])
        k = np.argmin(dist, axis=1)
        cable_distance = dist[np.arange(n), k]
        closest = np.column_stack([ii[k], jj[k]])
    else:
        cable_distance = np.full(n, np.inf)
        closest = np.full((n, 2), -1)
    through = np.zeros((n, m), dtype=bool)
    facets = _hull_facets(attach[0]) if n else None
    if facets is not None:
        p0, p1, p2 = attach[:, facets[:, 0]], attach[:, facets[:, 1]], attach[:, facets[:, 2]]
        normal = np.cross(p1 - p0, p2 - p0)  # (n, F, 3)
        centre = attach.mean(axis=1)[:, None]
        flip = np.einsum("nfk,nfk->nf", normal, centre - p0) > 0
        normal = np.where(flip[..., None], -normal, normal)  # outward
        offset = np.einsum("nfk,nfk->nf", normal, p0)
        d = anchor - attach  # (n, m, 3): from the attachment out along the cable
        nd = np.einsum("nfk,nmk->nmf", normal, d)
        slack = offset[:, None, :] - np.einsum("nfk,nmk->nmf", normal, attach)  # >= 0 inside
        scale = np.abs(offset).max(axis=1)[:, None, None] + 1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = slack / nd
        t_hi = np.where(nd > 0, bound, np.inf).min(axis=2, initial=1.0)
        t_lo = np.where(nd < 0, bound, -np.inf).max(axis=2, initial=0.0)
        parallel_out = ((np.abs(nd) <= 1e-15 * scale) & (slack < 0)).any(axis=2)
        through = (t_hi - t_lo > TOUCH) & ~parallel_out
    clear = (cable_distance >= clearance) & ~through.any(axis=1)
    return Interference(cable_distance, closest, through, clear)
