"""Camera framing: where to put a perspective camera so a point set fills the view."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from cablekit.arrays import FloatArray
from cablekit.errors import ViewerError

__all__ = ["CameraView", "fit_camera", "view_direction"]


class CameraView(NamedTuple):
    """A perspective camera looking at ``target`` from ``position``.

    Attributes:
        target: Point the camera looks at (the orbit centre) [m].
        position: Camera position [m].
        fov: Vertical field of view [deg].
        near: Near clipping distance [m].
        far: Far clipping distance [m].
        extent: Largest side of the framed points' bounding box [m].
    """

    target: FloatArray
    position: FloatArray
    fov: float
    near: float
    far: float
    extent: float


def view_direction(azimuth: float, elevation: float) -> FloatArray:
    """Unit vector from the target towards the camera.

    Args:
        azimuth: Angle about world z from +x [deg].
        elevation: Angle above the horizontal plane [deg].
    """
    az, el = math.radians(azimuth), math.radians(elevation)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def fit_camera(
    points: ArrayLike,
    *,
    azimuth: float = -60.0,
    elevation: float = 25.0,
    fov: float = 45.0,
    aspect: float = 4.0 / 3.0,
    margin: float = 1.12,
) -> CameraView:
    """The closest camera on a given bearing that sees every point.

    The camera looks at the centre of the points' bounding box along
    ``-view_direction(azimuth, elevation)``, with world z up. Its distance is
    the smallest for which every point lies inside the view frustum (vertical
    field of view ``fov``, width/height ``aspect``), times ``margin``; windows
    wider than ``aspect`` show the same height with more room at the sides.

    Args:
        points: ``(n, 3)`` points to frame [m].
        azimuth: Camera bearing about world z [deg].
        elevation: Camera height angle [deg], in (-90, 90).
        fov: Vertical field of view [deg], in (0, 180).
        aspect: Assumed viewport width / height [-], > 0.
        margin: Distance factor >= 1 leaving a border around the points [-].

    Raises:
        ViewerError: No finite points, or parameters out of range.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if not len(pts):
        raise ViewerError("nothing to frame: no finite points were given")
    if not 0 < fov < 180:
        raise ViewerError(f"fov = {fov} deg is not valid; valid: 0 < fov < 180")
    if not -90 < elevation < 90:
        raise ViewerError(f"elevation = {elevation} deg is not valid; valid: -90 < elevation < 90")
    if not aspect > 0 or not margin >= 1:
        raise ViewerError(f"aspect = {aspect}, margin = {margin}: need aspect > 0, margin >= 1")
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = 0.5 * (lo + hi)
    extent = float(max((hi - lo).max(), 1e-6))
    back = view_direction(azimuth, elevation)
    right = np.cross(-back, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -back)
    rel = pts - target
    x, y, z = rel @ right, rel @ up, rel @ back
    tan_v = math.tan(math.radians(fov) / 2)
    tan_h = tan_v * aspect
    distance = float(np.max(np.maximum(z + np.abs(x) / tan_h, z + np.abs(y) / tan_v)))
    distance = max(distance, extent * 1e-3) * margin
    radius = float(np.linalg.norm(rel, axis=1).max())
    near = max(distance - radius, distance * 1e-3) * 0.5
    far = (distance + radius) * 2.0
    return CameraView(target, target + distance * back, float(fov), near, far, extent)
