"""Workspace conditions of platform robots, batched over poses.

Two conditions, each with a signed **capacity margin** (the hyperplane
shifting method, Gouttefarde et al., IEEE T-RO 2015):

- ``"feasible"`` (wrench-feasible): every wrench of a required set, plus
  gravity (and optionally the inertial forces of an acceleration and a
  velocity box), can be balanced by tensions within their bounds;
- ``"closure"`` (wrench closure): any wrench can be produced with positive
  tensions (the cables positively span the wrench space).

The available wrench set of straight cables is the zonotope
``Z = {W t : t_min <= t <= t_max}`` with W the wrench matrix (world-frame
force on top, moment about the platform origin below: the convention of
:meth:`~cablekit.robots.CableRobot.wrench_matrix`). Its facets have normals
orthogonal to nv - 1 columns of W; the margin is::

    margin = min over facets f of (h_Z(n_f) - max_{c in R} n_f . c)    [N, N m]

with unit normals n_f, the support ``h_Z(n) = sum_i max(n.w_i t_min_i,
n.w_i t_max_i)`` and R the vertices of the wrench set the cables must
produce. Positive: the distance from R to the boundary of Z (a wrench ball
of that radius around every required wrench is available); negative: the
largest violation of a facet. The margin is a Euclidean distance in the
wrench space (N and N m mixed, as in the method's paper).

Facet normals are computed batched with numpy in the coordinates of a basis
of nv cable columns per pose (chosen by pivoted Gram-Schmidt, so that the
other columns have bounded coordinates): there a facet normal is a
generalized cross product of at most ``m - nv`` vectors (closed-form small
determinants), and one nv x nv inverse per pose maps it back.

Catenary cables change both their directions and their end forces with the
tension. The set computed here is the **linearisation at the inverse
dynamics solution** p* of the platform at rest under gravity alone: with
each cable's chord-tension
parameter p_i, the cable's platform wrench is ``w(p) ~ w(p*) + D (p - p*)``
(D: the wrench of the catenary's force derivatives d F_i / d p_i) and the
tension at each end ``T(p) ~ T(p*) + dT/dp (p - p*)``; the bounds at both
ends become a box on p, and the zonotope machinery applies to
``w(p*) - D p* + D [p_lo, p_hi]``. It is exact at p* (the same verdict as
:func:`~cablekit.control.inverse_dynamics` for gravity alone) and first-order
in the tension change elsewhere.

Every sample is computed on its own (a bad pose never fails a batch; it
gets ``feasible = False`` and a status) and a sample's answer does not
depend on the others of its batch.
"""

from __future__ import annotations

import enum
import itertools
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit.arrays import FloatArray, IntArray
from cablekit.control.cable_forces import PlatformCables
from cablekit.control.inverse_dynamics import CableModelKind, inverse_dynamics
from cablekit.errors import ConfigurationError, GimbalLockError
from cablekit.kinematics.cables import Straight, cable_model
from cablekit.robots.robot import CableRobot

__all__ = [
    "Condition",
    "Status",
    "WorkspaceResult",
    "WrenchSet",
    "evaluate",
    "facet_normals",
    "zonotope_margin",
]


#: Relative size below which a facet normal's generalized cross product is zero [-].
DEGENERATE = 1e-12
#: Poses computed together (the arrays of a block stay in the CPU caches) [-].
BLOCK = 1024
#: Largest number of vertices of a required wrench set (2^6 for a 6-D box) [-].
MAX_VERTICES = 4096

_STRAIGHT = Straight()


class Condition(str, enum.Enum):
    """The workspace condition :func:`evaluate` checks."""

    FEASIBLE = "feasible"  #: wrench-feasible: the required set within the tension bounds
    CLOSURE = "closure"  #: wrench closure: any wrench with positive tensions


class Status(enum.IntEnum):
    """Per-pose outcome of :func:`evaluate` (``WorkspaceResult.status``)."""

    INSIDE = 0  #: the condition holds (margin >= 0, or > 0 for closure)
    OUTSIDE = 1  #: computed; the condition fails (margin below 0)
    INVALID_POSE = 2  #: NaN/inf entries or the Euler pitch at +-pi/2
    ZERO_LENGTH = 3  #: a cable of zero length (its direction is undefined)
    DEGENERATE = 4  #: the cables span fewer than nv wrench directions
    NO_TENSIONS = 5  #: catenary: no inverse-dynamics solution to linearise at
    EMPTY_BOUNDS = 6  #: catenary: the linearised bounds of a cable leave no tension


class WrenchSet:
    """A set of external wrenches on the platform that the cables must balance.

    World frame, force [N] then moment about the platform origin [N m] (the
    wrench the environment or a payload applies *on* the platform, in
    addition to its weight). The condition holds when every vertex can be
    balanced, so a box is represented by its ``2^k`` vertices over the
    ``k`` axes whose bounds differ.

    Build with :meth:`box`, :meth:`points` or :meth:`zero`.
    """

    def __init__(self, vertices: FloatArray) -> None:
        """Hold ``vertices`` ``(k, 6)`` [N, N m]; use the class methods to build one."""
        self.vertices = vertices

    @classmethod
    def zero(cls) -> WrenchSet:
        """No external wrench (gravity alone)."""
        return cls(np.zeros((1, 6)))

    @classmethod
    def points(cls, wrenches: ArrayLike) -> WrenchSet:
        """A list of wrenches ``(k, 6)`` or one ``(6,)`` [N, N m].

        Raises:
            ConfigurationError: Wrong shape or non-finite entries.
        """
        arr = np.array(wrenches, dtype=float)
        if arr.ndim == 1:
            arr = arr[None]
        if arr.ndim != 2 or arr.shape[1] != 6 or len(arr) == 0:
            raise ConfigurationError(
                f"WrenchSet.points needs wrenches of shape (k, 6) or (6,) with k >= 1 "
                f"[fx fy fz mx my mz]; got shape {np.shape(wrenches)}"
            )
        if not np.isfinite(arr).all():
            raise ConfigurationError("WrenchSet.points: every wrench entry must be finite")
        return cls(arr)

    @classmethod
    def box(cls, lower: ArrayLike, upper: ArrayLike) -> WrenchSet:
        """The box ``lower <= w <= upper`` (each ``(6,)`` or a number) [N, N m].

        Raises:
            ConfigurationError: Non-finite bounds or ``lower > upper``.
        """
        lo = np.broadcast_to(np.asarray(lower, dtype=float), (6,)).copy()
        hi = np.broadcast_to(np.asarray(upper, dtype=float), (6,)).copy()
        bad = ~np.isfinite(lo) | ~np.isfinite(hi) | (lo > hi)
        if bad.any():
            i = int(np.argmax(bad))
            raise ConfigurationError(
                f"WrenchSet.box: axis {i} has lower = {lo[i]!r} and upper = {hi[i]!r}; "
                "valid: finite with lower <= upper"
            )
        return cls(_box_vertices(lo, hi))

    def __repr__(self) -> str:
        return f"WrenchSet({len(self.vertices)} vertices)"


def _box_vertices(lo: FloatArray, hi: FloatArray) -> FloatArray:
    """The ``2^k`` vertices ``(2^k, len(lo))`` of a box over its k axes of nonzero width."""
    axes = np.flatnonzero(hi > lo)
    if 2 ** len(axes) > MAX_VERTICES:
        raise ConfigurationError(
            f"a box over {len(axes)} axes has 2^{len(axes)} vertices; valid: at most "
            f"{MAX_VERTICES} (give fewer axes a nonzero width)"
        )
    out = np.tile(lo, (2 ** len(axes), 1))
    for bits, row in zip(itertools.product((0, 1), repeat=len(axes)), out):
        row[axes] = np.where(np.array(bits, dtype=bool), hi[axes], lo[axes])
    return out


class WorkspaceResult(NamedTuple):
    """The workspace condition at a batch of poses (leading axis n).

    Attributes:
        feasible: ``(n,)`` True where the condition holds.
        margin: ``(n,)`` signed capacity margin [N, N m] (module docstring);
            NaN where not computed (``status`` > OUTSIDE).
        limiting_cable: ``(n,)`` index of the cable that limits the margin
            (of the cables saturated on the limiting facet, the one with the
            largest share ``|n . w_i| (t_max_i - t_min_i)`` of its support),
            -1 where not computed.
        status: ``(n,)`` :class:`Status` codes.
        condition: The condition checked.
        model: The cable model's name.
        cable_names: The robot's cable names, for :meth:`reason`.
    """

    feasible: NDArray[np.bool_]
    margin: FloatArray
    limiting_cable: IntArray
    status: NDArray[np.int8]
    condition: Condition
    model: str
    cable_names: tuple[str, ...]

    def reason(self, k: int) -> str:
        """Why sample ``k`` is outside (``""`` where the condition holds)."""
        status = Status(int(self.status[k]))
        cable = int(self.limiting_cable[k])
        name = self.cable_names[cable] if cable >= 0 else "?"
        if status is Status.INSIDE:
            return ""
        if status is Status.OUTSIDE:
            what = "0" if self.condition is Condition.FEASIBLE else "or at 0"
            return (
                f"{self.condition.value}: capacity margin {self.margin[k]:.6g} N below {what} "
                f"(limiting cable {name!r})"
            )
        return {
            Status.INVALID_POSE: "the pose has NaN/inf entries or its Euler pitch at +-pi/2",
            Status.ZERO_LENGTH: "a cable has zero length (its direction is undefined)",
            Status.DEGENERATE: "the cables span fewer wrench directions than the platform has",
            Status.NO_TENSIONS: "the catenary inverse dynamics found no tensions to linearise at",
            Status.EMPTY_BOUNDS: "a cable's linearised tension bounds are empty (t_min > t_max "
            "at one of its ends)",
        }[status]

    @property
    def reasons(self) -> list[str]:
        """:meth:`reason` of every sample."""
        return [self.reason(k) for k in range(len(self.feasible))]


# -- the zonotope's facets and the margin --------------------------------------------


class _Subsets(NamedTuple):
    """The (d-1)-subsets of m positions [basis 0..d-1, others d..m-1] as minor tables.

    In basis coordinates the columns are ``[I | K]``; the normal y of a subset
    S is supported on the basis positions J missing from S, with
    ``y_J[a] = (-1)^a det K[J - {a}, S - basis]`` (a generalized cross
    product). ``minors`` lists every (rows, cols) minor of K needed, by size;
    ``Y[:, s, j] = sign[s, j] * features[:, feature[s, j]]`` with the features
    ``[0, 1, minors...]``.
    """

    minors: list[tuple[IntArray, IntArray]]  # per size k >= 1: rows (u, k), cols (u, k)
    feature: IntArray  # (nsub, d) into the features
    sign: FloatArray  # (nsub, d)
    members: NDArray[np.bool_]  # (nsub, m) True where a position is in the subset


def _subsets(d: int, m: int) -> _Subsets:
    combos = list(itertools.combinations(range(m), d - 1))
    members = np.zeros((len(combos), m), dtype=bool)
    keys: dict[tuple[tuple[int, ...], tuple[int, ...]], int] = {}
    entries = []
    for s, combo in enumerate(combos):
        members[s, list(combo)] = True
        missing = [j for j in range(d) if j not in combo]
        cols = tuple(c - d for c in combo if c >= d)
        for a, j in enumerate(missing):
            rows = tuple(b for b in missing if b != j)
            entries.append((s, j, (-1.0) ** a, keys.setdefault((rows, cols), len(keys))))
    by_size: dict[int, list[tuple[int, tuple[int, ...], tuple[int, ...]]]] = {}
    for (rows, cols), key in keys.items():
        by_size.setdefault(len(rows), []).append((key, rows, cols))
    feature = {}  # key -> column of the features [0, 1, minors of size 1, size 2, ...]
    minors = []
    for size in sorted(k for k in by_size if k > 0):
        items = by_size[size]
        base = 2 + sum(len(by_size[k]) for k in by_size if 0 < k < size)
        for pos, (key, _, _) in enumerate(items):
            feature[key] = base + pos
        minors.append((np.array([it[1] for it in items]), np.array([it[2] for it in items])))
    for key, _, _ in by_size.get(0, []):
        feature[key] = 1
    index = np.zeros((len(combos), d), dtype=int)  # feature 0 is the constant 0
    sign = np.ones((len(combos), d))
    for s, j, sg, key in entries:
        index[s, j], sign[s, j] = feature[key], sg
    return _Subsets(minors, index, sign, members)


def _det(M: FloatArray) -> FloatArray:
    """Determinants of ``(..., k, k)`` for small k (closed forms up to 3)."""
    k = M.shape[-1]
    if k == 1:
        return np.asarray(M[..., 0, 0])
    if k == 2:
        return np.asarray(M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0])
    if k == 3:
        a, b, c = M[..., 0, :], M[..., 1, :], M[..., 2, :]
        return np.asarray(np.einsum("...k,...k->...", a, np.cross(b, c)))
    return np.asarray(np.linalg.det(M))


def _pivoted_basis(A: FloatArray) -> tuple[IntArray, NDArray[np.bool_]]:
    """Per pose, d columns of ``A`` ``(n, d, m)`` by pivoted Gram-Schmidt, and full rank.

    Returns the permutation ``(n, m)`` (basis columns first, then the others
    in increasing order) and ``(n,)`` True where the d columns are independent.
    """
    n, d, m = A.shape
    R = A.transpose(0, 2, 1).copy()  # (n, m, d) columns as rows
    scale = np.sqrt(np.einsum("nmd,nmd->n", R, R) / max(m, 1))
    chosen = np.zeros((n, m), dtype=bool)
    order = np.empty((n, d), dtype=int)
    full = np.ones(n, dtype=bool)
    rows = np.arange(n)
    for k in range(d):
        norms = np.einsum("nmd,nmd->nm", R, R)
        norms[chosen] = -1.0
        j = np.argmax(norms, axis=1)
        best = np.sqrt(np.maximum(norms[rows, j], 0.0))
        full &= best > 1e-10 * np.maximum(scale, 1e-300)
        order[:, k] = j
        chosen[rows, j] = True
        with np.errstate(invalid="ignore", divide="ignore"):
            q = R[rows, j] / np.where(best > 0, best, 1.0)[:, None]  # (n, d)
        R = R - np.einsum("nm,nd->nmd", np.einsum("nmd,nd->nm", R, q), q)
    order.sort(axis=1)  # a deterministic order of the basis (any order is a basis)
    rest = np.argsort(chosen, axis=1, kind="stable")[:, : m - d]  # unchosen, increasing
    return np.concatenate([order, rest], axis=1), full


class Facets(NamedTuple):
    """The facet normals of zonotopes ``{A t}`` at a batch of poses.

    Attributes:
        normals: ``(n, F, d)`` unit facet normals (one per (d-1)-subset of
            the columns; NaN where the subset does not span a facet).
        projections: ``(n, F, m)`` ``normals @ A`` (cables in the robot's order).
        saturated: ``(n, F, m)`` True where cable i is not in the facet's
            subset (it sits at a bound on the facet).
        full_rank: ``(n,)`` True where the columns span the d-dimensional space.
    """

    normals: FloatArray
    projections: FloatArray
    saturated: NDArray[np.bool_]
    full_rank: NDArray[np.bool_]


def facet_normals(A: FloatArray) -> Facets:
    """Unit facet normals of the zonotopes spanned by the columns of ``A`` ``(n, d, m)``.

    One candidate per (d-1)-subset of the m columns: the unit vector
    orthogonal to them (computed in the coordinates of a pivoted basis of d
    columns, where it is a generalized cross product of at most m - d
    vectors). Subsets of rank < d - 1 give NaN.

    Raises:
        ConfigurationError: Fewer columns than dimensions (m < d).
    """
    n, d, m = A.shape
    if m < d:
        raise ConfigurationError(
            f"a zonotope of {m} cable columns cannot span {d} wrench dimensions; valid: m >= {d}"
        )
    perm, full = _pivoted_basis(A)
    Ap = np.take_along_axis(A, perm[:, None, :], axis=2)
    B_ok = np.where(full[:, None, None], Ap[:, :, :d], np.eye(d))  # singular poses: any basis
    Binv = np.linalg.inv(B_ok)
    K = Binv @ Ap[:, :, d:]  # (n, d, r): the other columns in basis coordinates
    sub = _subsets(d, m)
    features = [np.zeros((n, 1)), np.ones((n, 1))]
    for rows, cols in sub.minors:
        features.append(_det(K[:, rows[:, :, None], cols[:, None, :]]))
    Y = np.concatenate(features, axis=1)[:, sub.feature] * sub.sign  # (n, F, d)
    # normal = B^-T y (so that normal . A'_i = y . [I | K]_i in the permuted order)
    normal = Y @ Binv
    length = np.sqrt(np.einsum("nfd,nfd->nf", normal, normal))
    y_size = np.sqrt(np.einsum("nfd,nfd->nf", Y, Y))
    k_size = np.abs(K).max(axis=(1, 2), initial=1.0) ** (m - d)
    good = (y_size > DEGENERATE * k_size[:, None]) & full[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        inv_len = np.where(good, 1.0 / length, np.nan)
    normal *= inv_len[..., None]
    proj_perm = np.concatenate([Y, Y @ K], axis=2) * inv_len[..., None]  # (n, F, m) permuted
    inverse = np.argsort(perm, axis=1)
    proj = np.take_along_axis(proj_perm, inverse[:, None, :], axis=2)
    saturated = ~sub.members[:, inverse].transpose(1, 0, 2)
    return Facets(normal, proj, saturated, full)


class Margin(NamedTuple):
    """The result of :func:`zonotope_margin` (leading axis n)."""

    margin: FloatArray  # (n,) [N]; NaN where the zonotope is degenerate
    limiting_cable: IntArray  # (n,), -1 where NaN
    full_rank: NDArray[np.bool_]  # (n,)


def zonotope_margin(
    A: FloatArray,
    offset: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    required: list[FloatArray],
) -> Margin:
    """Capacity margin of the sets ``required`` in ``offset + A [lower, upper]``.

    Args:
        A: ``(n, d, m)`` wrench matrices.
        offset: ``(n, d)`` wrench at zero tensions [N, N m].
        lower: ``(n, m)`` or ``(m,)`` lower tension bounds [N].
        upper: ``(n, m)`` or ``(m,)`` upper tension bounds [N].
        required: Vertex sets ``(n, d, k_j)`` whose Minkowski sum is the
            wrench set the cables must produce [N, N m].

    Returns:
        The :class:`Margin` (min over facets of support minus the required
        set's support, unit normals).
    """
    n, d, m = A.shape
    facets = facet_normals(A)
    lo = np.broadcast_to(lower, (n, m))
    hi = np.broadcast_to(upper, (n, m))
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    P = facets.projections  # (n, F, m)
    spread = (np.abs(P) @ half[..., None])[..., 0]
    mid = (P @ centre[..., None])[..., 0] + (facets.normals @ offset[..., None])[..., 0]
    top = np.zeros_like(mid)
    bottom = np.zeros_like(mid)
    for vertices in required:
        proj = facets.normals @ vertices
        top += proj.max(axis=2)
        bottom += proj.min(axis=2)
    plus = spread + mid - top
    minus = spread - mid + bottom
    both = np.where(np.isnan(plus), np.inf, np.minimum(plus, minus))
    both = np.where(np.isnan(minus), np.inf, both)
    f = np.argmin(both, axis=1)
    rows = np.arange(n)
    margin = both[rows, f]
    ok = facets.full_rank & np.isfinite(margin)
    margin = np.where(ok, margin, np.nan)
    share = np.where(facets.saturated[rows, f], np.abs(P[rows, f]) * (hi - lo), -1.0)
    limiting = np.where(ok, np.argmax(np.nan_to_num(share, nan=-1.0), axis=1), -1)
    return Margin(margin, limiting, ok)


# -- the robot's side: wrench matrices, gravity, the required set --------------------


def _valid_rows(robot: CableRobot, poses: ArrayLike) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Poses as ``(n, nq)`` and True where a pose is finite and not at gimbal lock."""
    arr = np.asarray(poses, dtype=float)
    if arr.ndim == 1:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != robot.nq:
        raise ConfigurationError(
            f"{robot.name}: poses must have shape (n, {robot.nq}) or ({robot.nq},) "
            f"({', '.join(robot.joint_names)}); got {np.shape(poses)}"
        )
    ok = np.isfinite(arr).all(axis=1)
    try:
        robot.check_configuration(arr[ok])
    except GimbalLockError:
        for k in np.flatnonzero(ok):
            try:
                robot.check_configuration(arr[k])
            except GimbalLockError:
                ok[k] = False
    return arr, ok


def _motion_vertices(
    robot: CableRobot,
    qs: FloatArray,
    velocity: tuple[ArrayLike, ArrayLike] | None,
    acceleration: tuple[ArrayLike, ArrayLike] | None,
) -> list[FloatArray]:
    """Generalized inertial forces ``(n, nv, k)`` at the vertices of the motion boxes."""
    out = []
    nv = robot.nv
    model, data = robot.model, robot.scratch_data()
    zero = np.zeros(nv)
    if acceleration is not None:
        lo, hi = (np.broadcast_to(np.asarray(b, dtype=float), (nv,)) for b in acceleration)
        acc = _box_vertices(lo.copy(), hi.copy())  # (k, nv)
        M = robot.mass_matrix(qs)
        out.append(np.asarray(M @ acc.T))
    if velocity is not None:
        lo, hi = (np.broadcast_to(np.asarray(b, dtype=float), (nv,)) for b in velocity)
        vel = _box_vertices(lo.copy(), hi.copy())
        tau = np.empty((len(qs), nv, len(vel)))
        for k, q in enumerate(qs):
            for j, v in enumerate(vel):
                tau[k, :, j] = pin.rnea(model, data, q, v, zero)
        out.append(tau - robot.generalized_gravity(qs)[:, :, None])
    return out


def _check_box(
    name: str, box: tuple[ArrayLike, ArrayLike] | None, nv: int
) -> tuple[FloatArray, FloatArray] | None:
    if box is None:
        return None
    try:
        lo = np.broadcast_to(np.asarray(box[0], dtype=float), (nv,))
        hi = np.broadcast_to(np.asarray(box[1], dtype=float), (nv,))
    except (TypeError, ValueError, IndexError):
        raise ConfigurationError(
            f"{name} must be (lower, upper), each a number or {nv} numbers; got {box!r}"
        ) from None
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (lo <= hi).all()):
        raise ConfigurationError(f"{name}: bounds must be finite with lower <= upper; got {box!r}")
    return lo, hi


def evaluate(
    robot: CableRobot,
    poses: ArrayLike,
    required: WrenchSet | None = None,
    cable_model: str | CableModelKind = "straight",
    condition: str | Condition = "feasible",
    tension_bounds: tuple[ArrayLike, ArrayLike] | None = None,
    *,
    velocity: tuple[ArrayLike, ArrayLike] | None = None,
    acceleration: tuple[ArrayLike, ArrayLike] | None = None,
) -> WorkspaceResult:
    """The workspace condition and capacity margin of a platform robot at ``poses``.

    Args:
        robot: A platform robot (fixed anchors, attachments on one body).
        poses: Configurations ``(n, nq)`` or ``(nq,)`` [m, rad]; a row with
            NaN/inf or at gimbal lock gets ``Status.INVALID_POSE``.
        required: External wrenches on the platform to balance, beside its
            weight (``None``: none) [N, N m]; ignored by ``"closure"``.
        cable_model: ``"straight"`` or ``"catenary"`` (module docstring).
        condition: ``"feasible"`` or ``"closure"``.
        tension_bounds: ``(t_min, t_max)`` [N], numbers or ``(m,)``; ``None``:
            the spec's. Closure uses ``[0, t_max]`` (its margin: the radius of
            the wrench ball around 0 that such tensions produce).
        velocity: Optional joint-velocity box ``(lower, upper)`` ``(nv,)``
            [m/s, rad/s]: the Coriolis/centrifugal forces at its vertices join
            the required set (quadratic in v: a vertex evaluation).
        acceleration: Optional joint-acceleration box ``(lower, upper)``
            [m/s^2, rad/s^2]: ``M(q) a`` at its vertices (exact: linear in a).

    Returns:
        A :class:`WorkspaceResult`. For nv = 6 the wrench space is the world
        wrench (force, moment about the platform origin); for a robot with
        fewer DOF it is the generalized forces ``J^T w`` (a planar x, y,
        theta robot: fx, fy [N], mz [N m]).

    Raises:
        ConfigurationError: Not a platform robot, poses of the wrong shape,
            bad motion boxes.
        CableModelError: An unknown cable model name.
        TensionBoundsError: Bounds with t_min > t_max, negative or not finite.
    """
    cond = Condition(condition)
    model_name = CableModelKind(getattr(cable_model, "value", cable_model)).value
    if model_name not in ("straight", "catenary"):
        raise ConfigurationError(
            f"workspace cable_model {model_name!r} is not supported; valid: straight, catenary"
        )
    if not robot.is_platform:
        raise ConfigurationError(
            f"{robot.name}: the workspace needs a platform robot (fixed anchors, every cable "
            "ending on one moving body)"
        )
    lo, hi = robot.check_tension_bounds(tension_bounds, finite_max=True)
    nv = robot.nv
    vel = _check_box("velocity", velocity, nv)
    acc = _check_box("acceleration", acceleration, nv)
    wrenches = (WrenchSet.zero() if required is None else required).vertices
    qs_all, ok = _valid_rows(robot, poses)
    n = len(qs_all)
    feasible = np.zeros(n, dtype=bool)
    margin = np.full(n, np.nan)
    limiting = np.full(n, -1, dtype=int)
    status = np.full(n, Status.INVALID_POSE, dtype=np.int8)
    names = tuple(robot.cable_names)
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return WorkspaceResult(feasible, margin, limiting, status, cond, model_name, names)
    problem = _Problem(cond, model_name, lo, hi, wrenches, vel, acc)
    for start in range(0, len(idx), BLOCK):
        rows = idx[start : start + BLOCK]
        inside, value, cable, code = _block(robot, qs_all[rows], problem)
        feasible[rows], margin[rows], limiting[rows], status[rows] = inside, value, cable, code
    return WorkspaceResult(feasible, margin, limiting, status, cond, model_name, names)


class _Problem(NamedTuple):
    """What :func:`evaluate` checks, validated."""

    condition: Condition
    model: str
    lo: FloatArray
    hi: FloatArray
    wrenches: FloatArray
    velocity: tuple[FloatArray, FloatArray] | None
    acceleration: tuple[FloatArray, FloatArray] | None


def _block(
    robot: CableRobot, qs: FloatArray, problem: _Problem
) -> tuple[NDArray[np.bool_], FloatArray, IntArray, NDArray[np.int8]]:
    """Verdict, margin, limiting cable and status of valid poses ``qs`` ``(n, nq)``."""
    cond, lo, hi, wrenches = problem.condition, problem.lo, problem.hi, problem.wrenches
    nv, m = robot.nv, robot.num_cables
    cables = PlatformCables.of(robot, qs)
    world = nv == 6
    jt = cables.jt  # (n, nv, 6)
    unit = _STRAIGHT.state(cables.anchor, cables.attach, 1.0)
    good = np.asarray(unit.valid.all(axis=1) & (unit.length > 0).all(axis=1))
    code = np.where(good, Status.INSIDE, Status.ZERO_LENGTH).astype(np.int8)

    def to_space(cartesian: FloatArray) -> FloatArray:
        """World wrenches ``(n, 6, k)`` to the condition's wrench space ``(n, d, k)``."""
        return cartesian if world else np.asarray(jt @ cartesian)

    def from_generalized(tau: FloatArray) -> FloatArray:
        """Generalized forces ``(n, nv, k)`` to the wrench space (J^-T for nv = 6)."""
        if not world:
            return tau
        jt_ok = np.where(good[:, None, None], jt, np.eye(6))
        return np.asarray(np.linalg.solve(jt_ok, tau))

    if cond is Condition.CLOSURE:
        A = to_space(cables.cartesian(np.nan_to_num(unit.dforce)))
        offset = np.zeros((len(qs), A.shape[1]))
        required_sets = [np.zeros((len(qs), A.shape[1], 1))]
        t_lo, t_hi = np.zeros((1, m)), hi[None]
    else:
        ext = to_space(np.broadcast_to(wrenches.T, (len(qs), 6, len(wrenches))))
        gravity = robot.generalized_gravity(qs)[:, :, None]
        required_sets = [from_generalized(gravity), -ext]
        required_sets += [
            from_generalized(t)
            for t in _motion_vertices(robot, qs, problem.velocity, problem.acceleration)
        ]
        if problem.model == "straight":
            A = to_space(cables.cartesian(np.nan_to_num(unit.dforce)))
            offset = np.zeros((len(qs), A.shape[1]))
            t_lo, t_hi = lo[None], hi[None]
        else:
            A, offset, t_lo, t_hi, why = _catenary_zonotope(robot, qs, lo, hi, cables, to_space)
            code = np.where(code == Status.INSIDE, why, code).astype(np.int8)
    res = zonotope_margin(np.nan_to_num(A), np.nan_to_num(offset), t_lo, t_hi, required_sets)
    computed = code == Status.INSIDE
    code = np.where(computed & ~res.full_rank, Status.DEGENERATE, code).astype(np.int8)
    computed = code == Status.INSIDE
    inside = res.margin > 0 if cond is Condition.CLOSURE else res.margin >= 0
    inside = computed & inside
    code = np.where(computed & ~inside, Status.OUTSIDE, code).astype(np.int8)
    margin = np.where(computed, res.margin, np.nan)
    return inside, margin, np.where(computed, res.limiting_cable, -1), code


def _catenary_zonotope(
    robot: CableRobot,
    qs: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    cables: PlatformCables,
    to_space: object,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.int8]]:
    """The catenary's linearised available set at the gravity solution (module docstring).

    Returns the wrench matrix of d F / d p ``(n, d, m)``, the offset
    ``w(p*) - D p*`` ``(n, d)``, the parameter bounds ``(n, m)`` and a status per pose.
    """
    assert callable(to_space)
    n, nv = len(qs), robot.nv
    zero = np.zeros((n, nv))
    sol = inverse_dynamics(robot, qs, zero, zero, "catenary", (lo, hi))
    p = sol.parameters
    have = np.asarray(np.isfinite(p).all(axis=1))
    model = robot.derived(
        ("cable_model", "catenary"), lambda: cable_model("catenary", robot.cables)
    )
    p_safe = np.where(have[:, None], p, sol.straight_tensions)
    p_safe = np.where(np.isfinite(p_safe), p_safe, hi[None])
    state = model.state(cables.anchor, cables.attach, p_safe)
    have &= state.valid.all(axis=1)
    D = to_space(cables.cartesian(np.nan_to_num(state.dforce)))
    w_star = to_space(cables.cartesian(np.nan_to_num(state.force)).sum(axis=2)[..., None])[..., 0]
    offset = w_star - np.einsum("ndm,nm->nd", D, np.nan_to_num(p_safe))
    p_lo = model.minimum_parameter(cables.anchor, cables.attach) - p_safe  # as steps from p*
    p_hi = np.full_like(p_lo, np.inf)
    for tension, slope in (
        (state.tension, state.dtension),
        (state.anchor_tension, state.danchor_tension),
    ):  # lo <= T* + dT (p - p*) <= hi at each end (dT < 0 on a slack, sagging cable)
        with np.errstate(invalid="ignore", divide="ignore"):
            a, b = (lo - tension) / slope, (hi - tension) / slope
        flat = slope == 0  # the tension does not move: the bound holds or not
        inside = (lo <= tension) & (tension <= hi)
        a = np.where(flat, np.where(inside, -np.inf, np.inf), a)
        b = np.where(flat, np.where(inside, np.inf, -np.inf), b)
        p_lo = np.maximum(p_lo, np.minimum(a, b))
        p_hi = np.minimum(p_hi, np.maximum(a, b))
    p_lo, p_hi = p_safe + p_lo, p_safe + p_hi
    empty = ~(p_lo <= p_hi).all(axis=1)
    code = np.where(
        ~have, Status.NO_TENSIONS, np.where(empty, Status.EMPTY_BOUNDS, Status.INSIDE)
    ).astype(np.int8)
    usable = (code == Status.INSIDE)[:, None]
    return (
        np.asarray(D),
        np.asarray(offset),
        np.where(usable, p_lo, 0.0),
        np.where(usable, p_hi, 1.0),
        code,
    )
