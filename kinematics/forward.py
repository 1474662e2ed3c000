"""Forward kinematics and statics: the pose of a platform from its cables' unstretched lengths.

Given what the winches paid out (unstretched lengths L0 [m]), find the pose q
where the platform is in static equilibrium::

    J(q)^T (w_cables(q; L0) + wrench + w_gravity(q)) = 0

with J the platform Jacobian (world-aligned at the platform origin, linear
rows first), ``w_cables`` the wrench of the held cables
(:func:`~cablekit.control.cable_forces.held_wrench`), ``wrench`` an extra
wrench on the platform and ``w_gravity = [M g; (c - o) x M g]`` the weight of
the platform (mass M at its centre of mass c, o its origin;
``J^T w_gravity = -g(q)``, Pinocchio's generalized gravity).

- Catenaries (elastic or inextensible) on a 6-DOF platform: damped Newton
  on the pose and every cable's chord tension p together (the wrench
  balance at the catenaries' forces for p, and per cable the model's
  unstretched length at p equal to L0), one closed-form catenary
  evaluation with its analytic derivatives per iterate and no solve per
  cable; p is eliminated from each Newton system by the length rows, which
  leaves the 6 x 6 tangent stiffness of the held cables. Starts from ``q0``
  with the first-order sag tensions there.
- Elastic straight cables (and catenaries on other platforms): damped
  Newton on the generalized residual with the exact tangent
  ``J^T (d wrench / d twist) J``; the step is backtracked until the residual
  falls and every cable state is defined. Each sample starts from the
  *first-order pose*: the straight-line pose of lengths L0 (Gauss-Newton on
  the chords, from ``q0``), moved by one Gauss-Newton step by the difference
  between L0 and the unstretched length the model gives at that pose under
  the straight-line statics tensions (the cables' stretch and sag).
- Straight inextensible cables (m >= nv): Levenberg-Marquardt on the length
  residuals ``|A_i - B_i(q)| - L0_i`` with the analytic Jacobian ``-W^T J``;
  then the tensions that balance gravity and ``wrench`` at that pose (one
  solve for m = nv, the bounded minimum-norm distribution for m > nv).

Stability of a held-cable equilibrium: the tangent stiffness
``K = -J^T (d r / d twist) J`` (the Hessian of the potential energy in q at an
equilibrium of a 6-DOF platform) is positive definite. The straight
inextensible model has no stiffness of its own (its lengths fix the pose):
its eigenvalues are reported as ``inf`` and ``stable`` means converged with
every cable in tension.

Every sample is solved on its own: a sample that cannot be solved (a NaN or
non-positive length, an inextensible cable shorter than its chord allows, no
convergence, a slack cable) gets ``converged = False`` and a reason naming
the cable and the value, never an exception.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, NamedTuple, TypeVar

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from cablekit import validate
from cablekit.arrays import BoolArray, FloatArray
from cablekit.control.tension_distribution import TensionDistributor
from cablekit.errors import ConfigurationError
from cablekit.kinematics.cables import CableModel, Catenary, Straight, cable_model, plane_geometry
from cablekit.kinematics.cables.catenary import catenary_from_chord_tension
from cablekit.robots.robot import CableRobot, PlatformGeometry

__all__ = ["ForwardResult", "forward_kinematics"]


#: Default relative equilibrium / length tolerance [-].
FORWARD_TOL = 1e-10
#: Halvings of a Newton step before a sample stops (line search).
MAX_HALVINGS = 12
#: Gauss-Newton iterations of the straight-line start of a held-cable solve.
START_ITERATIONS = 20
#: Relative length residual at which the straight-line start stops [-].
START_TOL = 1e-9
#: A held solve that stalls with its residual below this is converged (rounding) [-].
STALL_TOL = 1e-9
#: Smallest eigenvalue relative to the largest that counts as positive [-].
STABLE_TOL = 1e-10
#: Distinct equilibria of a multi-start differ by more than this times the
#: robot's size in some attachment point [-].
DISTINCT_TOL = 1e-6
#: Along a trajectory, a sample whose attachment points move by more than this
#: times the largest change of the unstretched lengths found another branch [-].
JUMP_FACTOR = 20.0
#: Along a trajectory with warm start, every this many samples one is solved
#: from its own start; the samples between start from the interpolation of
#: those solutions.
WARM_STRIDE = 16
#: Solved samples whose Lagrange interpolation (in the sample index) starts a
#: sample between them: the error of the start falls as the stride to this power.
WARM_NODES = 6


class ForwardResult(NamedTuple):
    """Equilibrium poses and cable tensions (leading axis n = samples, m = cables).

    Attributes:
        q: ``(n, nq)`` equilibrium configurations [m, rad] (the last iterate
            where not converged).
        tensions: ``(n, m)`` tension at the platform attachment [N] (NaN
            where not converged).
        anchor_tensions: ``(n, m)`` tension at the anchor (winch) end [N].
        residual: ``(n,)`` relative residual [-]: held cables
            ``||J^T (w_cables + wrench + w_gravity)|| / (M |g| + ||wrench|| +
            sum of the tensions)`` (catenaries: that norm at the solved chord
            tensions plus the norm of the wrench change that holds the
            lengths exactly, to first order); straight inextensible cables
            ``max_i |l_i - L0_i| / max_i L0_i``.
        converged: ``(n,)`` True where an equilibrium with every cable taut
            was found to the tolerance.
        stable: ``(n,)`` True where converged and the tangent stiffness is
            positive definite (straight inextensible cables: converged).
        reason: Per sample ``""`` when converged, else why (the cable and its value).
        iterations: ``(n,)`` Newton / Levenberg-Marquardt iterations.
        stiffness: ``(n, nv)`` eigenvalues of the symmetrized tangent
            stiffness ``K = -d(generalized residual)/dq``, ascending
            [N/m, N m/rad, mixed]; ``inf`` for straight inextensible cables.
        asymmetry: ``(n,)`` ``||K - K^T|| / ||K||`` before symmetrizing [-]
            (rounding at an equilibrium; 0 for straight cables).
        lengths: ``(n, m)`` stretched cable lengths (arc lengths) [m].
        model: Name of the cable model used.
    """

    q: FloatArray
    tensions: FloatArray
    anchor_tensions: FloatArray
    residual: FloatArray
    converged: BoolArray
    stable: BoolArray
    reason: list[str]
    iterations: NDArray[np.int_]
    stiffness: FloatArray
    asymmetry: FloatArray
    lengths: FloatArray
    model: str


def forward_kinematics(
    robot: CableRobot,
    unstretched: ArrayLike,
    q0: ArrayLike | None = None,
    cable_model: str | CableModel = "straight",
    wrench: ArrayLike | None = None,
    n_starts: int = 1,
    *,
    warm_start: bool = True,
    tol: float = FORWARD_TOL,
    max_iterations: int = 50,
    seed: int = 0,
) -> ForwardResult:
    """The platform poses where cables of unstretched lengths ``unstretched`` hold it.

    Args:
        robot: A platform robot (:attr:`~cablekit.robots.CableRobot.is_platform`).
        unstretched: Unstretched cable lengths ``(m,)`` or ``(n, m)`` [m]
            (an elastic cable's whole run, ``l_drive`` included). A sample
            with a NaN or non-positive length is not solved (``converged``
            False, the reason names the cable).
        q0: Start configuration ``(nq,)`` of every sample, or ``(n, nq)``
            one per sample [m, rad]; default ``robot.neutral()``.
        cable_model: ``"straight"`` (inextensible, needs m >= nv),
            ``"elastic"`` (needs a finite EA), ``"catenary"`` (elastic or
            inextensible) built from the spec's cable parameters, or a
            :class:`~cablekit.kinematics.cables.CableModel` instance.
        wrench: Extra wrench on the platform ``(6,)`` or ``(n, 6)``, world
            frame, force [N] then moment about the platform origin [N m]
            (held constant as the platform moves: a force at the origin and a
            couple). Pass ``J^-T (g - rnea(q, v, a))`` to balance a motion.
        n_starts: Starts of a multi-start solve of one pose (n = 1): ``q0``
            and ``n_starts - 1`` random configurations around it. The result
            then has one row per distinct equilibrium found (converged, the
            platform's origin or axes, scaled by the robot's size, differing
            by more than :data:`DISTINCT_TOL` times that size), sorted by residual;
            one row (the best attempt, not converged) if none was found.
        warm_start: Along a trajectory (``n > 1``), continue the branch:
            samples 0, s, 2s, ... and the last (s = :data:`WARM_STRIDE`) are
            solved from their own starts, together; every other sample,
            together, from the Lagrange interpolation in the sample index of
            the :data:`WARM_NODES` solutions around it (fewer where those are
            not one converged branch: 4, then the 2 on either side; pose, and a
            catenary's chord tensions; its own start where even those two are
            not, or where that start fails); then, in order, a sample k that
            did not converge, or whose attachment points moved by more than
            ``JUMP_FACTOR`` times the largest change of its lengths from sample
            k - 1's (it found another equilibrium), is solved again from sample
            k - 1's solution. So a sample's answer depends on the other samples
            only through these starts (every answer is an equilibrium to
            ``tol``); with ``warm_start=False`` it depends on that sample alone.
        tol: Relative tolerance of the residual [-].
        max_iterations: Newton / Levenberg-Marquardt iterations per sample.
        seed: Seed of the multi-start's random starts.

    Returns:
        A :class:`ForwardResult`.

    Raises:
        ConfigurationError: Not a platform robot, mass outside the platform
            body, ``unstretched``/``q0``/``wrench`` of the wrong shape, a
            non-finite ``q0`` or ``wrench``, too few cables for the straight
            model, ``n_starts > 1`` with a batch.
        CableModelError: An unknown cable model name.
        ArgumentError: ``tol``, ``max_iterations`` or ``n_starts`` not valid.
    """
    tol = validate.tolerance("tol", tol)
    max_iterations = validate.iterations("max_iterations", max_iterations, minimum=1)
    n_starts = validate.iterations("n_starts", n_starts, minimum=1, maximum=100_000)
    problem = _Problem.of(robot, cable_model)
    L0, ok, why = problem.lengths(unstretched)
    n = len(L0)
    starts = problem.starts(q0, n)
    w_ext = problem.wrench(wrench, n)
    if n_starts > 1:
        if n != 1:
            raise ConfigurationError(
                f"{robot.name}: n_starts = {n_starts} solves one pose; unstretched has {n} "
                "samples (give one row, or n_starts = 1)"
            )
        return problem.multi_start(
            L0, ok, why, starts[0], w_ext, n_starts, seed, tol, max_iterations
        )
    if warm_start and n > 2:
        out, branch = problem.warm_solve(L0, ok, why, starts, w_ext, tol, max_iterations)
    else:
        out, branch = problem.solve(
            L0, ok, why, starts, w_ext, tol, max_iterations, points=warm_start and n > 1
        )
    if warm_start and n > 1:
        out = problem.retry_from_previous(out, branch, L0, ok, w_ext, tol, max_iterations)
    return out


class _Problem:
    """One robot and cable model: the checks, the starts and the solvers."""

    def __init__(self, robot: CableRobot, model: CableModel | None) -> None:
        self.robot = robot
        self.model = model  # None: straight inextensible
        rmodel = robot.model
        self.joint = robot.platform_joint()
        self.mass = float(sum(rmodel.inertias[j].mass for j in range(rmodel.njoints)))
        self.com_local = np.array(rmodel.inertias[self.joint].lever)
        self.weight = self.mass * np.array(rmodel.gravity.linear)  # (3,) [N]
        self.vector_space = rmodel.nq == rmodel.nv and all(
            rmodel.joints[j].nq == 1 for j in range(1, rmodel.njoints)
        )
        #: Newton in the platform twist (exact everywhere) for a 6-DOF platform
        self.twist = robot.nv == 6
        neutral = robot.platform_geometry(robot.neutral(), jacobian=False)
        self.size = float(np.ptp(neutral.anchor, axis=0).max()) or 1.0
        #: weights c with R com = sum_i c_i lever_i (exact when the COM is a
        #: combination of the attachment offsets), else None
        self.com_weights: FloatArray | None = None
        pin.forwardKinematics(rmodel, robot.data, robot.neutral())
        arm = robot.data.oMi[self.joint].rotation @ self.com_local
        levers = neutral.lever[0].T  # (3, m)
        c = np.linalg.lstsq(levers, arm, rcond=None)[0]
        if np.abs(levers @ c - arm).max() <= 1e-12 * (self.size + _norm(arm)):
            self.com_weights = c
        #: catenaries on a 6-DOF platform: Newton on the pose and chord tensions together
        self.chord = isinstance(model, Catenary) and self.twist

    @classmethod
    def of(cls, robot: CableRobot, name: str | CableModel) -> _Problem:
        if not robot.is_platform:
            raise ConfigurationError(
                f"{robot.name}: forward_kinematics solves platform robots (every cable one span "
                "from a fixed anchor to an attachment on one moving body); for a routed robot "
                "use cablekit.control.statics.solve_equilibrium"
            )
        rmodel = robot.model
        joint = robot.platform_joint()
        heavy = [
            rmodel.names[j]
            for j in range(1, rmodel.njoints)
            if j != joint and rmodel.inertias[j].mass > 0
        ]
        if heavy:
            raise ConfigurationError(
                f"{robot.name}: forward_kinematics needs all mass on the platform body (joint "
                f"{rmodel.names[joint]!r}); the bodies of joints {heavy} have mass"
            )
        model = cable_model(name, robot.cables)
        if type(model) is Straight:
            if robot.num_cables < robot.nv:
                raise ConfigurationError(
                    f"{robot.name}: the straight inextensible model needs at least nv = "
                    f"{robot.nv} cables to fix the pose; the robot has {robot.num_cables} "
                    "(use 'elastic' or 'catenary')"
                )
            return cls(robot, None)
        if type(model).held is CableModel.held:
            model.held(np.zeros((1, 3)), np.ones((1, 3)), np.ones(1))  # raises: no force law
        return cls(robot, model)

    # -- inputs -------------------------------------------------------------

    def lengths(self, unstretched: ArrayLike) -> tuple[FloatArray, BoolArray, dict[int, str]]:
        """Lengths as ``(n, m)``, which samples are usable and why the others are not."""
        robot, m = self.robot, self.robot.num_cables
        arr = self.numbers("unstretched", unstretched, "m")
        if arr.ndim not in (1, 2) or arr.shape[-1] != m:
            raise ConfigurationError(
                f"{robot.name}: unstretched must have shape ({m},) or (n, {m}) [m]; got {arr.shape}"
            )
        L0 = np.array(arr.reshape(-1, m))
        good = np.isfinite(L0) & (L0 > 0)
        ok = np.asarray(good.all(axis=1))
        why = {}
        for k in np.flatnonzero(~ok):
            i = int(np.argmin(good[k]))
            why[int(k)] = (
                f"cable {robot.cable_names[i]!r}: unstretched length {L0[k, i]!r} m is not "
                "valid (finite and > 0)"
            )
        L0[~ok] = 1.0  # placeholders, never used for a result
        return L0, ok, why

    def numbers(self, name: str, value: ArrayLike, unit: str) -> FloatArray:
        """``value`` as a float array, or a ConfigurationError naming ``name`` and its ``unit``."""
        try:
            return np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"{self.robot.name}: {name} must be an array of numbers [{unit}], got "
                f"{type(value).__name__}"
            ) from None

    def starts(self, q0: ArrayLike | None, n: int) -> FloatArray:
        robot = self.robot
        if q0 is None:
            return np.tile(robot.neutral(), (n, 1))
        qs, batched = robot.check_configuration(q0)
        if batched and len(qs) != n:
            raise ConfigurationError(
                f"{robot.name}: q0 has {len(qs)} samples and unstretched {n}; give one "
                f"configuration ({robot.nq},) or one per sample"
            )
        return np.array(np.broadcast_to(qs, (n, robot.nq)))

    def wrench(self, wrench: ArrayLike | None, n: int) -> FloatArray:
        robot = self.robot
        if wrench is None:
            return np.zeros((n, 6))
        arr = self.numbers("wrench", wrench, "N, N m")
        if arr.ndim not in (1, 2) or arr.shape[-1] != 6 or (arr.ndim == 2 and len(arr) != n):
            raise ConfigurationError(
                f"{robot.name}: wrench must have shape (6,) or ({n}, 6) [N, N m]; got {arr.shape}"
            )
        if not np.isfinite(arr).all():
            k, j = (int(i) for i in np.argwhere(~np.isfinite(arr.reshape(-1, 6)))[0])
            raise ConfigurationError(
                f"{robot.name}: wrench has a non-finite value at sample {k}, index {j}; every "
                "entry must be finite"
            )
        return np.array(np.broadcast_to(arr, (n, 6)))

    # -- shared pieces ------------------------------------------------------

    def integrate(self, qs: FloatArray, dq: FloatArray) -> FloatArray:
        if self.vector_space:
            return qs + dq
        model = self.robot.model
        return np.array([pin.integrate(model, q, d) for q, d in zip(qs, dq)])

    def gravity(self, qs: FloatArray, origin: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Weight wrench ``(n, 6)`` about the origin and its twist derivative ``(n, 6, 6)``."""
        return self.weight_at(self.com_arm(qs))

    def com_arm(self, qs: FloatArray, lever: FloatArray | None = None) -> FloatArray:
        """The COM from the platform origin ``(n, 3)`` [m] at ``qs``.

        From the attachments' lever arms ``lever`` ``(n, m, 3)`` where given
        and the COM is a combination of them, else by forward kinematics.
        """
        if lever is not None and self.com_weights is not None:  # R c = sum_i c_i R offset_i
            return np.asarray(np.einsum("m,nmk->nk", self.com_weights, lever))
        model, data, joint = self.robot.model, self.robot.data, self.joint
        arm = np.empty((len(qs), 3))
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            arm[k] = data.oMi[joint].rotation @ self.com_local
        return arm

    def weight_at(self, arm: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The weight's wrench ``(n, 6)`` with the COM at ``arm`` ``(n, 3)`` [m] from the origin.

        Also its twist derivative ``(n, 6, 6)``.
        """
        f = self.weight
        w = np.empty((len(arm), 6))
        w[:, :3] = f
        w[:, 3:] = np.cross(arm, f)
        # d((c - o) x f)/d theta = [f]x [c - o]x = (c - o) f^T - (f . (c - o)) I
        d = np.zeros((len(arm), 6, 6))
        d[:, 3:, 3:] = arm[:, :, None] * f[None, None, :]
        d[:, 3:, 3:] -= (arm @ f)[:, None, None] * np.eye(3)
        return w, d

    def chords(self, qs: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Chords ``(n, m)``, the length Jacobian dl/dq ``(n, m, nv)`` and W ``(n, 6, m)``."""
        geo = self.robot.platform_geometry(qs)
        assert geo.jacobian is not None
        d = geo.anchor - geo.attach
        chord = np.sqrt(np.einsum("nmk,nmk->nm", d, d))
        with np.errstate(all="ignore"):
            u = d / chord[..., None]
        W = np.concatenate([u, np.cross(geo.lever, u)], axis=2).transpose(0, 2, 1)
        return chord, -W.transpose(0, 2, 1) @ geo.jacobian, W

    def straight_pose(
        self, L0: FloatArray, qs: FloatArray, tol: float, iterations: int
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.int_]]:
        """Levenberg-Marquardt on chord(q) = L0 from ``qs``, every sample on its own.

        Returns q, the length residuals, the length Jacobian, W and the iterations.
        """
        n, nv = len(qs), self.robot.nv
        q = qs.copy()
        chord, Jl, W = self.chords(q)
        e = chord - L0
        err = _norm(e)
        mu = np.zeros(n)
        count = np.zeros(n, dtype=int)
        scale = L0.max(axis=1)
        active = np.isfinite(err)
        for _ in range(iterations * 4):
            active &= (np.abs(e).max(axis=1) > tol * scale) & (count < iterations)
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            Jk, ek = Jl[idx], e[idx]
            N = Jk.transpose(0, 2, 1) @ Jk
            diag = np.einsum("nii->ni", N)
            N = N + (mu[idx, None] * np.maximum(diag, 1e-12))[:, :, None] * np.eye(nv)
            step = _solve(N, -np.einsum("nmv,nm->nv", Jk, ek))
            trial = self.integrate(q[idx], step)
            c_t, J_t, W_t = self.chords(trial)
            e_t = c_t - L0[idx]
            err_t = _norm(e_t)
            better = err_t < err[idx]
            good = idx[better]
            q[good], e[good], Jl[good], W[good], err[good] = (
                trial[better], e_t[better], J_t[better], W_t[better], err_t[better]
            )  # fmt: skip
            count[idx] += 1
            mu[good] = np.where(mu[good] > 0, mu[good] / 4.0, 0.0)
            worse = idx[~better]
            mu[worse] = np.where(mu[worse] > 0, mu[worse] * 8.0, 1e-6)
            active[worse] &= mu[worse] < 1e12
        # one Gauss-Newton step more where converged: quadratic convergence takes
        # the lengths from the tolerance to rounding
        idx = np.flatnonzero(np.isfinite(err) & (np.abs(e).max(axis=1) <= tol * scale))
        if idx.size and tol < 1e-6:
            Jk = Jl[idx]
            step = _solve(Jk.transpose(0, 2, 1) @ Jk, -np.einsum("nmv,nm->nv", Jk, e[idx]))
            trial = self.integrate(q[idx], step)
            c_t, J_t, W_t = self.chords(trial)
            e_t = c_t - L0[idx]
            better = _norm(e_t) <= err[idx]
            good = idx[better]
            q[good], e[good], Jl[good], W[good] = (
                trial[better],
                e_t[better],
                J_t[better],
                W_t[better],
            )
        return q, e, Jl, W, count

    # -- the straight inextensible model ------------------------------------

    def solve(
        self,
        L0: FloatArray,
        ok: BoolArray,
        why: dict[int, str],
        qs: FloatArray,
        w_ext: FloatArray,
        tol: float,
        max_iterations: int,
        p0: FloatArray | None = None,
        *,
        points: bool = True,
    ) -> tuple[ForwardResult, _Branch]:
        """Every usable sample from its own start ``qs``; also the chord tensions and points.

        ``p0``: the catenaries' chord tensions to start from (default: the
        straight statics at ``qs``). The chord tensions ``(n, m)`` [N]
        returned are NaN for the other models; ``points=False`` skips the
        attachment points of the other models (NaN).
        """
        task = _Task(L0, ok, w_ext, dict(why), tol, max_iterations)
        if self.chord:
            return self._chord(task, qs, p0)
        out = self._straight(task, qs) if self.model is None else self._held(task, qs)
        return out, self.branch(out.q, points)

    def branch(self, qs: FloatArray, points: bool = True) -> _Branch:
        """No chord tensions, and the attachment points at ``qs`` (NaN without ``points``)."""
        n, m = len(qs), self.robot.num_cables
        attach = (
            self.robot.platform_geometry(qs, jacobian=False).attach
            if points
            else np.full((n, m, 3), np.nan)
        )
        return _Branch(np.full((n, m), np.nan), attach)

    def _straight(self, task: _Task, qs: FloatArray) -> ForwardResult:
        L0, ok, w_ext, reasons, tol, max_iterations = task
        robot = self.robot
        n, m, nv = len(L0), robot.num_cables, robot.nv
        q, e, _, W, iterations = self.straight_pose(L0, qs, tol, max_iterations)
        scale = L0.max(axis=1)
        residual = np.abs(e).max(axis=1) / scale
        met = ok & (residual <= tol)
        for k in np.flatnonzero(ok & ~met):
            i = int(np.nanargmax(np.abs(e[k]))) if np.isfinite(e[k]).any() else 0
            reasons[int(k)] = (
                f"cable {robot.cable_names[i]!r}: its length misses the unstretched length "
                f"{L0[k, i]:.9g} m by {e[k, i]:.3g} m at the closest pose found after "
                f"{iterations[k]} iterations: no pose has these lengths"
            )
        tensions = np.full((n, m), np.nan)
        idx = np.flatnonzero(met)
        if idx.size:
            geo = robot.platform_geometry(q[idx])
            assert geo.jacobian is not None
            wg, _ = self.gravity(q[idx], geo.origin)
            jt = geo.jacobian.transpose(0, 2, 1)
            G = jt @ W[idx]
            tau = -np.einsum("nvk,nk->nv", jt, wg + w_ext[idx])
            if m == nv:
                t = _solve(G, tau)
                bad = ~(_norm(np.einsum("nvm,nm->nv", G, t) - tau) <= 1e-9 * _norm(tau))
                for j in np.flatnonzero(bad):
                    reasons[int(idx[j])] = (
                        "the cable wrench matrix is singular at this pose: no tensions balance "
                        f"the load ({robot.name})"
                    )
                feasible = ~bad & (t > 0).all(axis=1)
                for j in np.flatnonzero(~bad & ~feasible):
                    i = int(np.argmin(t[j]))
                    reasons[int(idx[j])] = (
                        f"cable {robot.cable_names[i]!r} would need a tension of {t[j, i]:.6g} "
                        "N (it would push): no equilibrium with every cable taut at this pose"
                    )
            else:
                lo, hi = robot.tension_bounds
                qp = TensionDistributor(m, lo, hi, cable_names=robot.cable_names).solve(G, tau)
                t, feasible = qp.tensions, qp.feasible & (qp.tensions > 0).all(axis=1)
                for j in np.flatnonzero(~feasible):
                    reasons[int(idx[j])] = qp.reason[j] or "a cable would be slack"
            tensions[idx] = t
            met[idx] = feasible
        tensions[~met] = np.nan
        return ForwardResult(
            q=q,
            tensions=tensions,
            anchor_tensions=tensions.copy(),
            residual=np.where(ok, residual, np.nan),
            converged=met,
            stable=met.copy(),
            reason=[reasons.get(k, "") for k in range(n)],
            iterations=iterations,
            stiffness=np.where(met[:, None], np.inf, np.nan) * np.ones((n, nv)),
            asymmetry=np.zeros(n),
            lengths=np.where(ok[:, None], e + L0, np.nan),
            model="straight",
        )

    # -- held cables ----------------------------------------------------------

    def first_order(self, L0: FloatArray, qs: FloatArray, w_ext: FloatArray) -> FloatArray:
        """A start ``(n, nq)`` where every cable is shorter than its unstretched length allows.

        At the start pose: the straight-line statics tensions (least squares,
        clipped to >= 1 % of the load per cable) and the model's unstretched
        length U of each cable at its chord under that tension, so
        ``U - chord`` estimates its stretch and sag (capped to 5 % of L0).
        Cables whose chord is longer than ``L0 - (U - chord) / 2`` are then
        pulled to that chord by minimum-norm Gauss-Newton steps of those
        cables only (rotations weighted by the platform's lever arms), at
        most :data:`START_ITERATIONS` times.
        """
        assert self.model is not None
        model, q = self.model, qs.copy()
        load = _norm(self.weight) + _norm(w_ext[:, :3])
        floor = 0.01 * load[:, None] / L0.shape[1]
        chord, _, W = self.chords(q)
        geo = self.robot.platform_geometry(q)
        assert geo.jacobian is not None
        wg, _ = self.gravity(q, geo.origin)
        jt = geo.jacobian.transpose(0, 2, 1)
        tau = -np.einsum("nvk,nk->nv", jt, wg + w_ext)
        with np.errstate(all="ignore"):
            t = np.einsum("nmv,nv->nm", np.linalg.pinv(jt @ W), tau)
            t = np.maximum(np.where(np.isfinite(t), t, 0.0), floor)
            A = np.broadcast_to(geo.anchor, geo.attach.shape)
            U = model.state(A, geo.attach, model.parameter_from_tension(A, geo.attach, t))
            excess = np.where(np.isfinite(U.unstretched), U.unstretched - chord, 0.0)
        target = L0 - 0.5 * np.clip(excess, -0.05 * L0, 0.05 * L0)
        weight = self.column_scale(geo.lever)
        active = np.ones(len(q), dtype=bool)
        for _ in range(START_ITERATIONS):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            chord, Jl, _ = self.chords(q[idx])
            e = chord - target[idx]
            over = e > 0
            go = over.any(axis=1)
            active[idx[~go]] = False
            if not go.any():
                break
            Jo = np.where(over[..., None], Jl, 0.0)[go] * weight
            step = -weight * np.einsum(
                "nvm,nm->nv", np.linalg.pinv(Jo, rcond=1e-10), np.where(over, e, 0.0)[go]
            )
            q[idx[go]] = self.integrate(q[idx[go]], np.where(np.isfinite(step), step, 0.0))
        return q

    def column_scale(self, lever: FloatArray) -> FloatArray:
        """Per-coordinate scale ``(nv,)``: 1 for translations, 1 / lever arm for rotations."""
        rmodel = self.robot.model
        arm = float(np.sqrt(np.einsum("...k,...k->...", lever, lever)).max(initial=0.0)) or 1.0
        out = np.ones(self.robot.nv)
        for j in range(1, rmodel.njoints):
            joint = rmodel.joints[j]
            if "R" in joint.shortname() and "P" not in joint.shortname():
                out[joint.idx_v : joint.idx_v + joint.nv] = 1.0 / arm
        return out

    def _held(self, task: _Task, qs: FloatArray, first_order: bool = True) -> ForwardResult:
        L0, ok, w_ext, reasons = task.L0, task.ok, task.w_ext, task.reasons
        robot, model = self.robot, self.model
        assert model is not None
        n, m, nv = len(L0), robot.num_cables, robot.nv
        q = qs.copy()
        if first_order and ok.any():
            idx = np.flatnonzero(ok)
            q[idx] = self.first_order(L0[idx], q[idx], w_ext[idx])
        ev = _Evaluation.empty(n, m, nv)
        idx = np.flatnonzero(ok)
        if idx.size:
            ev.put(idx, self.evaluate(q[idx], L0[idx], w_ext[idx]))

        def system(idx: NDArray[np.int_]) -> tuple[FloatArray, FloatArray]:
            if self.twist:  # Newton in the twist: d wrench / d twist, exact everywhere
                return ev.Dw[idx], -ev.Rw[idx]
            return ev.K[idx], -ev.R[idx]

        def line(idx: NDArray[np.int_], x: FloatArray) -> _Line[_Evaluation]:
            # a twist step is dq = J^-1 dtwist (exact to first order)
            step = _solve(ev.J[idx], x) if self.twist else x

            def trial(rows: NDArray[np.int_], alpha: FloatArray) -> _Trial[_Evaluation]:
                sub = idx[rows]
                q_t = self.integrate(q[sub], alpha[:, None] * step[rows])
                tr = self.evaluate(q_t, L0[sub], w_ext[sub], ev.force[sub])
                return _Trial((q_t,), tr, tr.norm)

            return _Line(ev.norm[idx], trial)

        iterations, converged = _damped_newton(
            ev,
            (q,),
            task,
            system=system,
            line=line,
            why_invalid=lambda k: "at the start pose: " + self.invalid_reason(q[k], L0[k]),
            why_stalled=lambda k: self.stall_reason(ev, k),
        )
        slack = converged & ev.slack.any(axis=1)
        for k in np.flatnonzero(slack):
            i = int(np.argmax(ev.slack[k]))
            reasons[int(k)] = (
                f"cable {robot.cable_names[i]!r} is slack at the equilibrium found (chord "
                f"{ev.lengths[k, i]:.9g} m, unstretched length {L0[k, i]:.9g} m)"
            )
        converged &= ~slack
        return self.held_result(ev, ev.K, q, task, converged, iterations)

    def evaluate(
        self,
        qs: FloatArray,
        L0: FloatArray,
        w_ext: FloatArray,
        start: FloatArray | None = None,
    ) -> _Evaluation:
        """Generalized residual, its q-derivative and the cable state at ``qs``.

        ``start``: the cable forces of nearby poses (the current iterate), from
        which an iterative cable model starts its own solve.
        """
        # (imported here: cablekit.control imports cablekit.kinematics)
        from cablekit.control.cable_forces import held_wrench

        assert self.model is not None
        with np.errstate(all="ignore"):
            hw = held_wrench(self.robot, self.model, qs, L0, start)
            geo = hw.geometry
            assert geo.jacobian is not None
            wg, dg = self.gravity(qs, geo.origin)
            J = geo.jacobian
            jt = J.transpose(0, 2, 1)
            R = np.einsum("nvk,nk->nv", jt, hw.wrench + w_ext + wg)
            Dw = hw.dwrench + dg
            K = jt @ Dw @ J
            st = hw.state
            scale = _norm(self.weight) + _norm(w_ext) + np.abs(st.tension).sum(axis=1)
            wres = hw.wrench + w_ext + wg
            norm = _norm(wres) if self.twist else _norm(R)
            valid = st.valid.all(axis=1) & np.isfinite(norm) & np.isfinite(K).all(axis=(1, 2))
            return _Evaluation(
                R=R,
                K=K,
                norm=np.where(valid, norm, np.inf),
                residual=np.where(valid, _norm(R) / scale, np.inf),
                valid=np.asarray(valid),
                tensions=st.tension,
                anchor_tensions=st.anchor_tension,
                lengths=st.length,
                slack=st.slack,
                state_valid=st.valid,
                Rw=wres,
                Dw=Dw,
                J=J,
                force=st.force,
            )

    def invalid_reason(self, q: FloatArray, L0: FloatArray) -> str:
        """Name the cable whose state is undefined at pose q, with its values."""
        assert self.model is not None
        geo = self.robot.platform_geometry(q[None], jacobian=False)
        chord = np.linalg.norm(geo.anchor - geo.attach[0], axis=1)
        st = self.model.held(geo.anchor, geo.attach[0], L0)
        bad = ~st.valid
        i = int(np.argmax(bad)) if bad.any() else int(np.argmin(L0 - chord))
        return (
            f"cable {self.robot.cable_names[i]!r} has no defined state (unstretched length "
            f"{L0[i]:.9g} m, chord {chord[i]:.9g} m; an inextensible catenary must be longer "
            "than its chord, and a catenary's ends must not be above one another)"
        )

    def stall_reason(self, ev: _Evaluation, k: int) -> str:
        names = self.robot.cable_names
        if ev.slack[k].any():
            i = int(np.argmax(ev.slack[k]))
            return f"cable {names[i]!r} is slack (no tension) at the last iterate"
        return self.largest_tension(ev.tensions[k])

    def largest_tension(self, t: FloatArray) -> str:
        """Name the cable of the largest tension ``t`` ``(m,)`` [N] at the last iterate."""
        if np.isfinite(t).any():
            i = int(np.nanargmax(t))
            return (
                f"cable {self.robot.cable_names[i]!r} carries the largest tension, {t[i]:.6g} N, "
                "at the last iterate"
            )
        return "the cable states are undefined at the last iterate"

    # -- catenaries: the pose and the chord tensions together ------------------

    def chord_start(self, qs: FloatArray, w_ext: FloatArray) -> FloatArray:
        """Chord tensions ``(n, m)`` [N] to start from at poses ``qs``: the first-order sag.

        The minimum-norm tensions of straight cables that balance the weight
        and ``wrench`` at ``qs`` while each also carries half its own weight
        at the attachment (``CableModel.weight_share``, as inverse dynamics
        starts), at least 1 % of the load per cable (and above the
        catenary's slack limit).
        """
        assert isinstance(self.model, Catenary)
        geo = self.robot.platform_geometry(qs, jacobian=False)
        d = geo.anchor - geo.attach
        chord = _norm(d)
        u = d / chord[..., None]
        W = np.concatenate([u, np.cross(geo.lever, u)], axis=2)  # (n, m, 6)
        share = self.model.weight_share(geo.anchor, geo.attach)  # (n, m) [N] down at B
        lx, ly = geo.lever[..., 0], geo.lever[..., 1]
        hang = np.stack([0 * share, 0 * share, -share, -ly * share, lx * share, 0 * share], -1)
        load = -(self.weight_wrench(geo.lever, qs)[0] + w_ext + hang.sum(axis=1))
        with np.errstate(all="ignore"):
            G = W.transpose(0, 2, 1) @ W
            t = np.einsum("nmk,nk->nm", W, _solve(G, load))
            floor = 0.01 * (_norm(self.weight) + _norm(w_ext[:, :3]))[:, None] / d.shape[1]
            floor = np.maximum(floor, 2.0 * self.model.minimum_parameter(geo.anchor, geo.attach))
            return np.asarray(np.maximum(np.where(np.isfinite(t), t, 0.0), floor))

    def weight_wrench(self, lever: FloatArray, qs: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`gravity` from the attachments' lever arms (the COM a combination of them)."""
        return self.weight_at(self.com_arm(qs, lever))

    def _chord(
        self, task: _Task, qs: FloatArray, p0: FloatArray | None = None
    ) -> tuple[ForwardResult, _Branch]:
        """Damped Newton on the pose and the chord tensions of catenaries together.

        Unknowns: the pose (a twist step, as in :meth:`_held`) and each
        cable's chord tension p; equations: the wrench balance at the forces
        the catenaries of tension p exert, and per cable ``U(p, A, B(q)) =
        L0`` (U the model's unstretched length). One catenary evaluation
        (closed form when inextensible) per iterate, no solve per cable: the
        tensions are eliminated from the Newton system by their (diagonal)
        length rows, leaving a 6 x 6 system whose matrix is the tangent
        stiffness of the held cables. The tensions are updated in
        ``y = 1 / p^2``, in which the unstretched length of a nearly taut
        cable is nearly linear. Starts from ``qs`` and the chord tensions
        ``p0`` (default, and for rows that are not all finite and > 0:
        :meth:`chord_start`).

        Returns the result, the chord tensions ``(n, m)`` [N] (NaN where
        not converged) and the attachment points at the last iterates.
        """
        L0, ok, w_ext = task.L0, task.ok, task.w_ext
        robot = self.robot
        n, m, nv = len(L0), robot.num_cables, robot.nv
        q = qs.copy()
        p = np.full((n, m), np.nan)
        idx = np.flatnonzero(ok)
        if idx.size:
            pk = np.full((idx.size, m), np.nan) if p0 is None else np.array(p0[idx])
            cold = ~(pk > 0).all(axis=1) | ~np.isfinite(pk).all(axis=1)
            if cold.any():
                pk[cold] = self.chord_start(q[idx[cold]], w_ext[idx[cold]])
            p[idx] = pk
        if idx.size == n:
            ev = self.chord_evaluate(q, p, L0, w_ext)
        else:
            ev = _Chord.empty(n, m, nv)
            if idx.size:
                ev.put(idx, self.chord_evaluate(q[idx], p[idx], L0[idx], w_ext[idx]))

        def system(idx: NDArray[np.int_]) -> tuple[FloatArray, FloatArray]:
            # the twist of the reduced system: dp holds the lengths, gap + C twist + D dp = 0
            hold = ev.gap[idx] / ev.D[idx]  # dp that holds the lengths at the current pose
            return ev.S[idx], np.einsum("nkm,nm->nk", ev.B[idx], hold) - ev.Rw[idx]

        def line(idx: NDArray[np.int_], twist: FloatArray) -> _Line[_Chord]:
            D, gap, Rw = ev.D[idx], ev.gap[idx], ev.Rw[idx]
            dp = -(gap / D) - np.einsum("nmk,nk->nm", ev.C[idx], twist) / D
            dq = _solve(ev.J[idx], twist)
            pk = p[idx]
            y = 1.0 / (pk * pk)
            dy = -2.0 * dp / (pk * pk * pk)
            # the merit: the wrench residual and the force the length gaps stand for
            # (|dF/dp| / |dU/dp| per cable), scaled at the current iterate
            weight = 1.0 / np.abs(D)

            def trial(rows: NDArray[np.int_], alpha: FloatArray) -> _Trial[_Chord]:
                sub = idx[rows]
                y_t = y[rows] + alpha[:, None] * dy[rows]
                with np.errstate(all="ignore"):
                    p_t = np.where(y_t > 0, 1.0 / np.sqrt(y_t), np.nan)
                q_t = self.integrate(q[sub], alpha[:, None] * dq[rows])
                tr = self.chord_evaluate(q_t, p_t, L0[sub], w_ext[sub])
                return _Trial((q_t, p_t), tr, np.hypot(_norm(tr.Rw), _norm(weight[rows] * tr.gap)))

            return _Line(np.hypot(_norm(Rw), _norm(weight * gap)), trial)

        iterations, converged = _damped_newton(
            ev,
            (q, p),
            task,
            system=system,
            line=line,
            why_invalid=lambda k: "at the start: " + self.chord_reason(ev, k, L0[k]),
            why_stalled=lambda k: self.chord_reason(ev, k, L0[k]),
        )
        K = ev.J.transpose(0, 2, 1) @ ev.S @ ev.J  # dR/dq with the lengths held
        nan = ~converged
        return (
            self.held_result(ev, K, q, task, converged, iterations),
            _Branch(np.where(nan[:, None], np.nan, p), ev.attach),
        )

    def held_result(
        self,
        ev: _Chord | _Evaluation,
        K: FloatArray,
        q: FloatArray,
        task: _Task,
        converged: BoolArray,
        iterations: NDArray[np.int_],
    ) -> ForwardResult:
        """The result of a held-cable solve: stability from ``K = dR/dq`` ``(n, nv, nv)``."""
        assert self.model is not None
        ok, reasons = task.ok, task.reasons
        n, nv = K.shape[0], K.shape[1]
        Ks = 0.5 * (K + K.transpose(0, 2, 1))
        stiff = -Ks  # K = -dR/dq
        with np.errstate(invalid="ignore"):
            asym = _norm((K - K.transpose(0, 2, 1)).reshape(n, -1)) / _norm(K.reshape(n, -1))
        eig = np.full((n, nv), np.nan)
        fin = np.isfinite(stiff).all(axis=(1, 2))
        if fin.any():
            eig[fin] = np.linalg.eigvalsh(stiff[fin])
        with np.errstate(invalid="ignore"):
            stable = converged & (eig[:, 0] > STABLE_TOL * np.abs(eig).max(axis=1))
        nan = ~converged
        return ForwardResult(
            q=q,
            tensions=np.where(nan[:, None], np.nan, ev.tensions),
            anchor_tensions=np.where(nan[:, None], np.nan, ev.anchor_tensions),
            residual=np.where(ok, ev.residual, np.nan),
            converged=converged,
            stable=np.asarray(stable),
            reason=[reasons.get(k, "") if not converged[k] else "" for k in range(n)],
            iterations=iterations,
            stiffness=eig,
            asymmetry=np.asarray(asym),
            lengths=np.where(nan[:, None], np.nan, ev.lengths),
            model=self.model.name,
        )

    def chord_evaluate(
        self, qs: FloatArray, p: FloatArray, L0: FloatArray, w_ext: FloatArray
    ) -> _Chord:
        """The joint residual at poses ``qs`` and chord tensions ``p``, with its derivatives.

        With d = A - B (c = |d|, u = d / c, l the span, h the rise, e the
        horizontal unit vector from B to A), the force of a catenary on B is
        ``F = (p u_xy, V_B)``, so ``dF/dB = -(p / c) (E_xy - u_xy u^T) - z g^T``
        with ``E_xy = diag(1, 1, 0)`` and ``g = dV_B/dl (e, 0) + dV_B/dh z``;
        ``dF/dp = (u_xy, dV_B/dp)``; ``a = dU/dB = -(dU/dl (e, 0) + dU/dh z)``.
        The twist t moves B by ``Q^T t`` with ``Q = [I; [lever]x]``, and a
        force F at B is the wrench ``Q F``, so every rank-one piece
        ``x y^T`` of the held stiffness ``dF/dB - dF/dp a^T / (dU/dp)`` is
        ``(Q x)(Q y)^T`` in the tangent, plus ``[F]x [lever]x = lever F^T -
        (F . lever) I`` in the moment rows (the lever turning).
        """
        model = self.model
        assert isinstance(model, Catenary)
        n, m = p.shape
        geo, finite = self.geometry(qs)
        J = geo.jacobian
        assert J is not None
        lever = geo.lever
        d = geo.anchor - geo.attach
        finite &= np.isfinite(d).all(axis=(1, 2)) & np.isfinite(J).all(axis=(1, 2))
        if not finite.all():  # (a placeholder where the geometry is not finite)
            d = np.where(finite[:, None, None], d, 1.0)
        span, rise, e = plane_geometry(geo.anchor, geo.anchor - d)
        with np.errstate(all="ignore"):
            prof, der, valid = catenary_from_chord_tension(span, rise, model.unit_weight,
                                                           model.ea, p)  # fmt: skip
            # per-cable components (n, m), cable axis last: numpy's fast path
            dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
            lx, ly, lz = lever[..., 0], lever[..., 1], lever[..., 2]
            ex, ey = e[..., 0], e[..., 1]
            chord = np.sqrt(dx * dx + dy * dy + dz * dz)
            u_all = d.transpose(0, 2, 1) / chord[:, None]  # (n, 3, m)
            u = (u_all[:, 0], u_all[:, 1], u_all[:, 2])
            e_xy = e[..., :2].transpose(0, 2, 1)  # (n, 2, m)
            k = p / chord
            D, U_l, U_h = (der.unstretched[..., j] for j in range(3))
            V_p, V_l, V_h = (der.v_attach[..., j] for j in range(3))
            force = np.stack([k * dx, k * dy, prof.v_attach], axis=2)  # (n, m, 3) F on B
            fp = (u[0], u[1], V_p)  # dF/dp
            a = (-ex * U_l, -ey * U_l, -U_h)  # dU/dB
            # the held stiffness per cable in B: M = dF/dB - dF/dp a^T / (dU/dp), row r
            # column j; S = sum_i Q_i M_i Q_i^T with Q = [I; [lever]x] is one
            # (6, 3m) @ (3m, 6) product of QM (column blocks j of m cables) and Q
            cf = -1.0 / D
            A = np.stack(a, axis=1)  # (n, 3, m): a_j
            QM = np.empty((n, 6, 3, m))
            QM[:, 0] = (cf * u[0])[:, None] * A + (k * u[0])[:, None] * u_all
            QM[:, 1] = (cf * u[1])[:, None] * A + (k * u[1])[:, None] * u_all
            QM[:, 0, 0] -= k
            QM[:, 1, 1] -= k
            QM[:, 2] = (cf * V_p)[:, None] * A
            QM[:, 2, :2] -= e_xy * V_l[:, None]
            QM[:, 2, 2] -= V_h
            QM[:, 3] = ly[:, None] * QM[:, 2] - lz[:, None] * QM[:, 1]
            QM[:, 4] = lz[:, None] * QM[:, 0] - lx[:, None] * QM[:, 2]
            QM[:, 5] = lx[:, None] * QM[:, 1] - ly[:, None] * QM[:, 0]
            Q = np.zeros((n, 6, 3, m))
            Q[:, 0, 0] = Q[:, 1, 1] = Q[:, 2, 2] = 1.0
            Q[:, 4, 0], Q[:, 5, 0] = lz, -ly
            Q[:, 3, 1], Q[:, 5, 1] = -lz, lx
            Q[:, 3, 2], Q[:, 4, 2] = ly, -lx
            S = QM.reshape(n, 6, 3 * m) @ Q.reshape(n, 6, 3 * m).transpose(0, 2, 1)
            # the lever turning, of the cable forces and of the weight f at the COM
            # (arm c): [F]x [lever]x = lever F^T - (F . lever) I in the moment rows
            f, arm = self.weight, self.com_arm(qs, lever)
            turn = lever.transpose(0, 2, 1) @ force + arm[:, :, None] * f
            S[:, 3:, 3:] += turn - np.trace(turn, axis1=1, axis2=2)[:, None, None] * np.eye(3)
            Rw = np.empty((n, 6))  # F + f and lever x F + arm x f, from turn
            Rw[:, :3] = np.einsum("nmk->nk", force) + f
            Rw[:, 3] = turn[:, 1, 2] - turn[:, 2, 1]
            Rw[:, 4] = turn[:, 2, 0] - turn[:, 0, 2]
            Rw[:, 5] = turn[:, 0, 1] - turn[:, 1, 0]
            Rw += w_ext
            Bt = _wrenches(fp, lx, ly, lz)  # (n, 6, m): d wrench / d p
            C = _wrenches(a, lx, ly, lz).transpose(0, 2, 1)  # (n, m, 6): d U / d twist
            gap = prof.unstretched - L0
            jt = J.transpose(0, 2, 1)
            correction = np.einsum("nkm,nm->nk", Bt, gap / D)  # the wrench that holds the lengths
            scale = _norm(self.weight) + _norm(w_ext) + np.abs(prof.tension_attach).sum(axis=1)
            residual = (
                _norm(np.einsum("nvk,nk->nv", jt, Rw))
                + _norm(np.einsum("nvk,nk->nv", jt, correction))
            ) / scale
            ok = (
                finite
                & valid.all(axis=1)
                & np.isfinite(residual)
                & np.isfinite(S).all(axis=(1, 2))
                & (D < 0).all(axis=1)
            )
        return _Chord(
            Rw=Rw,
            gap=gap,
            S=S,
            B=Bt,
            C=C,
            D=D,
            J=J,
            valid=np.asarray(ok),
            residual=np.where(ok, residual, np.inf),
            tensions=prof.tension_attach,
            anchor_tensions=prof.tension_anchor,
            lengths=prof.length,
            chords=chord,
            state_valid=np.asarray(valid),
            attach=geo.attach,
        )

    def geometry(self, qs: FloatArray) -> tuple[PlatformGeometry, BoolArray]:
        """:meth:`CableRobot.platform_geometry` and which poses it accepts.

        A pose it rejects (an Euler singularity) is replaced by the neutral
        configuration, to be marked invalid by the caller.
        """
        try:
            return self.robot.platform_geometry(qs), np.ones(len(qs), dtype=bool)
        except ConfigurationError:
            pass
        good = np.ones(len(qs), dtype=bool)
        for k, q in enumerate(qs):
            try:
                self.robot.check_configuration(q)
            except ConfigurationError:
                good[k] = False
        safe = np.where(good[:, None], qs, self.robot.neutral())
        return self.robot.platform_geometry(safe), good

    def chord_reason(self, ev: _Chord, k: int, L0: FloatArray) -> str:
        """Name the cable that keeps sample k from an equilibrium, with its values."""
        names = self.robot.cable_names
        chords = ev.chords[k]
        inextensible = ~np.isfinite(self.model.ea) if isinstance(self.model, Catenary) else True
        short = inextensible & (L0 <= chords)
        if short.any():
            i = int(np.argmax(np.where(short, chords - L0, -np.inf)))
            return (
                f"cable {names[i]!r}: unstretched length {L0[i]:.9g} m is not longer than its "
                f"chord {chords[i]:.9g} m at the last iterate (an inextensible catenary must be)"
            )
        if not ev.state_valid[k].all():
            i = int(np.argmin(ev.state_valid[k]))
            return (
                f"cable {names[i]!r} has no defined catenary at the last iterate (unstretched "
                f"length {L0[i]:.9g} m, chord {chords[i]:.9g} m)"
            )
        return self.largest_tension(ev.tensions[k])

    # -- trajectories and multi-start ------------------------------------------

    def warm_solve(
        self,
        L0: FloatArray,
        ok: BoolArray,
        why: dict[int, str],
        starts: FloatArray,
        w_ext: FloatArray,
        tol: float,
        max_iterations: int,
    ) -> tuple[ForwardResult, _Branch]:
        """A trajectory: every :data:`WARM_STRIDE`-th sample first, the others between them.

        Samples 0, s, 2s, ... and the last are solved from their own starts,
        together; then every other sample, together, from the interpolation
        of those solutions (:meth:`between`), and a sample whose interpolated
        start does not converge again from its own start.
        """
        n = len(L0)
        coarse = np.unique(np.r_[np.arange(0, n, WARM_STRIDE), n - 1])
        fine = np.setdiff1d(np.arange(n), coarse)

        def run(
            rows: NDArray[np.int_], qs: FloatArray, p0: FloatArray | None = None
        ) -> tuple[ForwardResult, _Branch]:
            sub = {j: why[int(k)] for j, k in enumerate(rows) if int(k) in why}
            return self.solve(L0[rows], ok[rows], sub, qs, w_ext[rows], tol, max_iterations, p0)

        out_c, branch_c = run(coarse, starts[coarse])
        if not fine.size:
            return out_c, branch_c
        qs, p0, usable = self.between(coarse, fine, out_c, branch_c, L0, starts[fine])
        out_f, branch_f = run(fine, qs, p0)
        order = np.argsort(np.r_[coarse, fine])
        out = _take(_concat(out_c, out_f), order)
        branch = _Branch(*(np.concatenate([c, f])[order] for c, f in zip(branch_c, branch_f)))
        again = fine[usable & ok[fine] & ~out_f.converged]
        if again.size:
            out_a, branch_a = run(again, starts[again])
            won = np.flatnonzero(out_a.converged)
            out = _assign(out, again[won], out_a, won)
            branch.put(again[won], branch_a, won)
        return out, branch

    def between(
        self,
        coarse: NDArray[np.int_],
        fine: NDArray[np.int_],
        out_c: ForwardResult,
        branch_c: _Branch,
        L0: FloatArray,
        own: FloatArray,
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """Starts of the samples ``fine`` from the solutions ``out_c`` of the samples ``coarse``.

        Two solved samples next to one another in ``coarse`` are on one branch
        when both converged and their attachment points differ by at most
        ``JUMP_FACTOR`` times the largest change of the lengths between them
        plus ``DISTINCT_TOL`` times the robot's size. A sample k starts from
        the Lagrange interpolation, in the sample index, of the
        :data:`WARM_NODES` solved samples around it (as many on either side;
        at the ends of the trajectory the nearest ones) when every two
        neighbours among them are on one branch; else of the 4, else of the 2
        around it; else from ``own`` (its own start). Interpolated: the pose
        (on the configuration space) and a catenary's chord tensions [N].

        Returns the starts ``(len(fine), nq)``, the chord tensions (NaN: a
        catenary's first-order start) and which samples start from others.
        """
        nc = len(coarse)
        points = branch_c.attach
        moved = np.abs(points[1:] - points[:-1]).max(axis=(1, 2))
        room = (
            JUMP_FACTOR * np.abs(L0[coarse[1:]] - L0[coarse[:-1]]).max(axis=1)
            + DISTINCT_TOL * self.size
        )
        # breaks[j]: pairs off one branch among the first j pairs of coarse samples
        on_branch = out_c.converged[1:] & out_c.converged[:-1] & (moved <= room)
        breaks = np.r_[0, np.cumsum(~on_branch)]
        i0 = np.searchsorted(coarse, fine) - 1  # coarse[i0] < fine < coarse[i0 + 1]
        qs = own.copy()
        p0 = np.full((fine.size, L0.shape[1]), np.nan)
        todo = np.ones(fine.size, dtype=bool)
        for count in (WARM_NODES, 4, 2):
            if count > nc or not todo.any():
                continue
            j0 = np.clip(i0 - (count // 2 - 1), 0, nc - count)  # the first node
            rows = np.flatnonzero(todo & (breaks[j0 + count - 1] == breaks[j0]))
            nodes = j0[rows, None] + np.arange(count)  # (k, count) into coarse
            t = coarse[nodes].astype(float)
            x = fine[rows].astype(float)
            w = np.ones(nodes.shape)
            for a in range(count):
                for b in range(count):
                    if a != b:
                        w[:, a] *= (x - t[:, b]) / (t[:, a] - t[:, b])
            qs[rows] = self.combine(out_c.q[nodes], w)
            p0[rows] = np.einsum("kj,kjm->km", w, branch_c.params[nodes])
            todo[rows] = False
        return qs, p0, ~todo

    def combine(self, qs: FloatArray, w: FloatArray) -> FloatArray:
        """Affine combinations ``sum_j w_j q_j`` ``(n, nq)`` of configurations ``(n, k, nq)``.

        ``w`` ``(n, k)`` sums to 1 per row; off a vector space, the
        combination of the tangent vectors from the first configuration.
        """
        if self.vector_space:
            return np.asarray(np.einsum("nj,njk->nk", w, qs))
        model = self.robot.model
        out = np.empty((len(qs), model.nq))
        for r, (row, wr) in enumerate(zip(qs, w)):
            dq = np.zeros(model.nv)
            for c, qk in zip(wr[1:], row[1:]):
                dq += c * pin.difference(model, row[0], qk)
            out[r] = pin.integrate(model, row[0], dq)
        return out

    def retry_from_previous(
        self,
        out: ForwardResult,
        branch: _Branch,
        L0: FloatArray,
        ok: BoolArray,
        w_ext: FloatArray,
        tol: float,
        max_iterations: int,
    ) -> ForwardResult:
        """Continue the branch along a trajectory: samples that failed or jumped, from k - 1.

        A sample k (in order) is solved again from the solution of sample
        k - 1 when it did not converge from its own start, or when one of its
        attachment points is further from sample k - 1's than
        ``JUMP_FACTOR * max |L0_k - L0_(k-1)| + DISTINCT_TOL * size`` (it
        found another equilibrium). The new solution replaces the old one if
        it converged. Catenaries start from sample k - 1's chord tensions too.
        """
        points, conv = branch.attach, out.converged
        n = len(L0)
        # the samples to look at (vectorised), then in order, each replacement
        # making its successor one to look at again
        moved = np.abs(points[1:] - points[:-1]).max(axis=(1, 2))
        room = JUMP_FACTOR * np.abs(L0[1:] - L0[:-1]).max(axis=1) + DISTINCT_TOL * self.size
        todo = set((np.flatnonzero(ok[1:] & conv[:-1] & (~conv[1:] | (moved > room))) + 1).tolist())
        if not todo:
            return out
        fields: dict[str, Any] = {
            f: (list(x) if f == "reason" else np.array(x))
            for f, x in zip(ForwardResult._fields, list[Any](out))
            if f != "model"
        }
        params, points, conv = branch.params.copy(), points.copy(), fields["converged"]

        def candidate(k: int) -> bool:
            if not (ok[k] and conv[k - 1]):
                return False
            if not conv[k]:
                return True
            moved = np.abs(points[k] - points[k - 1]).max()
            room = JUMP_FACTOR * np.abs(L0[k] - L0[k - 1]).max() + DISTINCT_TOL * self.size
            return bool(moved > room)

        while todo:
            k = min(todo)
            todo.discard(k)
            if not candidate(k):
                continue
            row = slice(k, k + 1)
            start = fields["q"][k - 1 : k]
            one, b = self.solve(
                L0[row], ok[row], {}, start, w_ext[row], tol, max_iterations, params[k - 1 : k]
            )
            if self.model is not None and not self.chord and not one.converged[0]:
                again = _Task(L0[row], ok[row], w_ext[row], {}, tol, max_iterations)
                one = self._held(again, start, first_order=False)
                b = self.branch(one.q)
            if one.converged[0]:
                for f, v in fields.items():
                    v[k] = getattr(one, f)[0]
                params[k], points[k] = b.params[0], b.attach[0]
                if k + 1 < n:
                    todo.add(k + 1)
        return ForwardResult(model=out.model, **fields)

    def multi_start(
        self,
        L0: FloatArray,
        ok: BoolArray,
        why: dict[int, str],
        q0: FloatArray,
        w_ext: FloatArray,
        n_starts: int,
        seed: int,
        tol: float,
        max_iterations: int,
    ) -> ForwardResult:
        """Every distinct equilibrium found from ``q0`` and random starts around it."""
        starts = self.random_starts(q0, n_starts, seed)
        s = len(starts)
        L0s, oks, ws = np.repeat(L0, s, 0), np.repeat(ok, s, 0), np.repeat(w_ext, s, 0)
        why_s = {k: why[0] for k in range(s)} if 0 in why else {}
        out, _ = self.solve(L0s, oks, why_s, starts, ws, tol, max_iterations, points=False)
        if self.model is not None and not self.chord:
            # the random starts as given too, not only through their first-order start
            raw = self._held(
                _Task(L0s, oks, ws, dict(why_s), tol, max_iterations), starts, first_order=False
            )
            out = _concat(out, raw)
        found = np.flatnonzero(out.converged)
        if found.size == 0:
            with np.errstate(invalid="ignore"):
                best = int(np.nanargmin(np.where(np.isnan(out.residual), np.inf, out.residual)))
            return _take(out, np.array([best]))
        order = found[np.argsort(out.residual[found], kind="stable")]
        points = self.placements(out.q[order])
        keep: list[int] = []
        for j in range(len(order)):
            if all(np.abs(points[j] - points[i]).max() > DISTINCT_TOL * self.size for i in keep):
                keep.append(j)
        return _take(out, order[keep])

    def placements(self, qs: FloatArray) -> FloatArray:
        """Platform origin and its axes scaled by the robot's size, ``(n, 4, 3)`` [m]."""
        model, data, joint = self.robot.model, self.robot.data, self.joint
        out = np.empty((len(qs), 4, 3))
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            placement = data.oMi[joint]
            out[k, 0] = placement.translation
            out[k, 1:] = placement.translation + self.size * placement.rotation.T
        return out

    def random_starts(self, q0: FloatArray, n_starts: int, seed: int) -> FloatArray:
        """``q0`` and ``n_starts - 1`` random configurations around it (valid ones only)."""
        robot, rmodel = self.robot, self.robot.model
        rng = np.random.default_rng(seed)
        spread = np.zeros(robot.nv)
        for j in range(1, rmodel.njoints):
            joint = rmodel.joints[j]
            kind = joint.shortname()
            scale = 0.25 * self.size if "P" in kind or "Translation" in kind else np.pi
            spread[joint.idx_v : joint.idx_v + joint.nv] = scale
        out = [q0]
        for _ in range(n_starts - 1):
            q = self.integrate(q0[None], (rng.uniform(-1.0, 1.0, robot.nv) * spread)[None])[0]
            try:
                robot.check_configuration(q)
            except ConfigurationError:
                continue
            out.append(q)
        return np.array(out)


class _Branch(NamedTuple):
    """What a solve hands on along a trajectory, per sample: the next samples' starts."""

    params: FloatArray  # (n, m) catenary chord tensions [N] (NaN: not converged, other models)
    attach: FloatArray  # (n, m, 3) attachment points at the poses returned [m]

    def put(self, idx: NDArray[np.int_], other: _Branch, rows: NDArray[np.int_]) -> None:
        for mine, theirs in zip(self, other):
            mine[idx] = theirs[rows]


class _Task(NamedTuple):
    """The samples of one solve and its limits: what every solver of :class:`_Problem` takes."""

    L0: FloatArray  # (n, m) unstretched lengths [m] (placeholders where not ok)
    ok: BoolArray  # (n,) the samples to solve
    w_ext: FloatArray  # (n, 6) extra wrench [N, N m]
    reasons: dict[int, str]  # why a sample did not converge (the solver adds to it)
    tol: float  # relative tolerance of the residual [-]
    max_iterations: int


class _Chord(NamedTuple):
    """The joint (pose, chord tension) residual of a batch of catenary-held poses."""

    Rw: FloatArray  # (n, 6) wrench residual at the chord tensions [N, N m]
    gap: FloatArray  # (n, m) U(p) - L0 [m]
    S: FloatArray  # (n, 6, 6) d Rw / d twist with the lengths held (p eliminated)
    B: FloatArray  # (n, 6, m) d Rw / d p [-, m]
    C: FloatArray  # (n, m, 6) d U / d twist [-, m]
    D: FloatArray  # (n, m) d U / d p [m/N]
    J: FloatArray  # (n, 6, nv) platform Jacobian
    valid: BoolArray
    residual: FloatArray  # (n,) relative residual (inf where invalid)
    tensions: FloatArray
    anchor_tensions: FloatArray
    lengths: FloatArray
    chords: FloatArray  # (n, m) [m]
    state_valid: BoolArray  # (n, m) the catenary is defined
    attach: FloatArray  # (n, m, 3) attachment points [m]

    @classmethod
    def empty(cls, n: int, m: int, nv: int) -> _Chord:
        nan = np.nan
        return cls(
            np.full((n, 6), nan),
            np.full((n, m), nan),
            np.full((n, 6, 6), nan),
            np.full((n, 6, m), nan),
            np.full((n, m, 6), nan),
            np.full((n, m), nan),
            np.full((n, 6, nv), nan),
            np.zeros(n, dtype=bool),
            np.full(n, np.inf),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.zeros((n, m), dtype=bool),
            np.full((n, m, 3), nan),
        )

    def put(self, idx: NDArray[np.int_], other: _Chord) -> None:
        for mine, theirs in zip(self, other):
            mine[idx] = theirs

    def take(self, rows: NDArray[np.int_] | BoolArray) -> _Chord:
        return _Chord._make(x[rows] for x in self)


class _Evaluation(NamedTuple):
    """The held-cable residual of a batch at its current poses."""

    R: FloatArray  # (n, nv) generalized residual [N, N m]
    K: FloatArray  # (n, nv, nv) dR/dq
    norm: FloatArray  # (n,) ||R|| (inf where invalid)
    residual: FloatArray  # (n,) relative residual
    valid: BoolArray
    tensions: FloatArray
    anchor_tensions: FloatArray
    lengths: FloatArray
    slack: BoolArray
    state_valid: BoolArray
    Rw: FloatArray  # (n, 6) wrench residual [N, N m]
    Dw: FloatArray  # (n, 6, 6) its twist derivative
    J: FloatArray  # (n, 6, nv) platform Jacobian
    force: FloatArray  # (n, m, 3) cable forces on the attachments (the next start)

    @classmethod
    def empty(cls, n: int, m: int, nv: int) -> _Evaluation:
        nan = np.nan
        return cls(
            np.full((n, nv), nan),
            np.full((n, nv, nv), nan),
            np.full(n, np.inf),
            np.full(n, np.inf),
            np.zeros(n, dtype=bool),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.full((n, m), nan),
            np.zeros((n, m), dtype=bool),
            np.zeros((n, m), dtype=bool),
            np.full((n, 6), nan),
            np.full((n, 6, 6), nan),
            np.full((n, 6, nv), nan),
            np.full((n, m, 3), nan),
        )

    def put(self, idx: NDArray[np.int_], other: _Evaluation) -> None:
        for mine, theirs in zip(self, other):
            mine[idx] = theirs

    def take(self, mask: BoolArray) -> _Evaluation:
        return _Evaluation._make(x[mask] for x in self)


_E = TypeVar("_E", _Evaluation, _Chord)


@dataclass(frozen=True)
class _Trial(Generic[_E]):
    """Trial iterates of a line search, one row per sample still searching."""

    point: tuple[FloatArray, ...]  # the unknowns, in the order of the solve's point
    evaluation: _E
    merit: FloatArray  # (k,) the merit to decrease


@dataclass(frozen=True)
class _Line(Generic[_E]):
    """A Newton or Levenberg-Marquardt step of some samples, to be backtracked."""

    merit: FloatArray  # (k,) the merit at the current iterates
    #: the trial iterates of ``rows`` (positions among the samples stepped) a
    #: fraction ``alpha`` ``(len(rows),)`` of the way along the step
    trial: Callable[[NDArray[np.int_], FloatArray], _Trial[_E]]


class _Newton(NamedTuple):
    """What :func:`_damped_newton` did per sample."""

    iterations: NDArray[np.int_]
    converged: BoolArray


def _damped_newton(
    ev: _E,
    point: tuple[FloatArray, ...],
    task: _Task,
    *,
    system: Callable[[NDArray[np.int_]], tuple[FloatArray, FloatArray]],
    line: Callable[[NDArray[np.int_], FloatArray], _Line[_E]],
    why_invalid: Callable[[int], str],
    why_stalled: Callable[[int], str],
) -> _Newton:
    """Damped Newton with backtracking, every sample on its own, from ``point`` evaluated in ``ev``.

    Each iteration solves the square system ``A x = b`` that ``system(rows)``
    gives at the current iterates (Levenberg-Marquardt ``(A^T A + mu
    tr(A^T A) / dim I) x = A^T b`` where Newton stalled before), and halves
    the step ``line(rows, x)`` (at most :data:`MAX_HALVINGS` times) until
    its merit falls by the Armijo factor ``1 - 1e-4 alpha`` and the trial is
    valid. The damping mu falls 100-fold on a move (to 0 below 1e-6) and
    grows 100-fold on a stall; a sample stops when ``ev.residual <= tol``,
    when it stalls with the residual at rounding (:data:`STALL_TOL`, which
    counts as converged), when mu exceeds 1e6, or after ``max_iterations``.

    ``point`` (the unknowns, arrays of n rows) and ``ev`` are updated in
    place; ``reasons`` gets why each usable sample (``ok``) did not
    converge, ``why_invalid(k)`` where its start is not valid and
    ``why_stalled(k)`` naming the cable at its last iterate.
    """
    ok, reasons, tol, max_iterations = task.ok, task.reasons, task.tol, task.max_iterations
    n = len(ok)
    iterations = np.zeros(n, dtype=int)
    converged = np.zeros(n, dtype=bool)
    mu = np.zeros(n)  # Levenberg-Marquardt damping (0: Newton)
    active = ok.copy()
    bad = active & ~ev.valid
    for k in np.flatnonzero(bad):
        reasons[int(k)] = why_invalid(int(k))
    active &= ~bad
    for _ in range(max_iterations + 1):
        done = active & (ev.residual <= tol)
        converged |= done
        active &= ~done & (iterations < max_iterations)
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        A, b = system(idx)
        step = _solve(A, b)
        damped = mu[idx] > 0
        if damped.any():  # Levenberg-Marquardt where Newton stalled
            Ad = A[damped]
            N = Ad.transpose(0, 2, 1) @ Ad
            ridge = mu[idx][damped] * np.einsum("nii->n", N) / N.shape[1]
            N = N + ridge[:, None, None] * np.eye(N.shape[1])
            step[damped] = _solve(N, np.einsum("nji,nj->ni", Ad, b[damped]))
        search = line(idx, step)
        alpha = np.ones(idx.size)
        pending = np.arange(idx.size)
        for _h in range(MAX_HALVINGS + 1):
            a = alpha[pending]
            tr = search.trial(pending, a)
            accept = tr.evaluation.valid & (tr.merit < search.merit[pending] * (1.0 - 1e-4 * a))
            acc = idx[pending[accept]]
            for x, x_t in zip(point, tr.point):
                x[acc] = x_t[accept]
            ev.put(acc, tr.evaluation if accept.all() else tr.evaluation.take(accept))
            pending = pending[~accept]
            if pending.size == 0:
                break
            alpha[pending] *= 0.5
        iterations[idx] += 1
        still = np.zeros(idx.size, dtype=bool)
        still[pending] = True
        moved = idx[~still]
        mu[moved] = np.where(mu[moved] > 1e-6, mu[moved] * 0.01, 0.0)
        stalled = idx[pending]
        if stalled.size:
            at_rounding = ev.residual[stalled] <= STALL_TOL
            converged[stalled[at_rounding]] = True
            active[stalled[at_rounding]] = False
            rest = stalled[~at_rounding]
            mu[rest] = np.maximum(mu[rest] * 100.0, 1e-6)
            give_up = rest[mu[rest] > 1e6]
            for k in give_up:
                reasons[int(k)] = (
                    f"neither Newton nor Levenberg-Marquardt steps lower the residual "
                    f"({ev.residual[k]:.3g}): " + why_stalled(int(k))
                )
            active[give_up] = False
    for k in np.flatnonzero(ok & ~converged):
        reasons.setdefault(
            int(k),
            f"no equilibrium found after {iterations[k]} Newton iterations (residual "
            f"{ev.residual[k]:.3g}): " + why_stalled(int(k)),
        )
    return _Newton(iterations, converged)


def _take(out: ForwardResult, idx: NDArray[np.int_]) -> ForwardResult:
    """The rows ``idx`` of a result."""
    values: list[Any] = list(out)
    return ForwardResult._make(
        x if f == "model" else [x[i] for i in idx] if f == "reason" else x[idx]
        for f, x in zip(ForwardResult._fields, values)
    )


def _assign(
    out: ForwardResult, dst: NDArray[np.int_], other: ForwardResult, src: NDArray[np.int_]
) -> ForwardResult:
    """``out`` with its rows ``dst`` replaced by the rows ``src`` of ``other``."""
    values: list[Any] = []
    for f, x, y in zip(ForwardResult._fields, list[Any](out), list[Any](other)):
        if f == "model":
            values.append(x)
        elif f == "reason":
            row = list(x)
            for i, j in zip(dst, src):
                row[int(i)] = y[int(j)]
            values.append(row)
        else:
            arr = np.array(x)
            arr[dst] = y[src]
            values.append(arr)
    return ForwardResult._make(values)


def _concat(a: ForwardResult, b: ForwardResult) -> ForwardResult:
    """Two results one after the other (the model of the first)."""
    first: list[Any] = list(a)
    second: list[Any] = list(b)
    return ForwardResult._make(
        x if f == "model" else x + y if f == "reason" else np.concatenate([x, y])
        for f, x, y in zip(ForwardResult._fields, first, second)
    )


def _norm(x: FloatArray) -> FloatArray:
    return np.asarray(np.sqrt(np.einsum("...k,...k->...", x, x)))


def _wrenches(
    x: tuple[FloatArray, FloatArray, FloatArray], lx: FloatArray, ly: FloatArray, lz: FloatArray
) -> FloatArray:
    """The wrenches ``(x, lever x x)`` ``(n, 6, m)`` of forces given by components ``(n, m)``."""
    x0, x1, x2 = x
    return np.stack([x0, x1, x2, ly * x2 - lz * x1, lz * x0 - lx * x2, lx * x1 - ly * x0], axis=1)


def _solve(M: FloatArray, b: FloatArray) -> FloatArray:
    """M^-1 b per sample; the pseudo-inverse where M is singular (never raises)."""
    with np.errstate(all="ignore"):
        try:
            x = np.linalg.solve(M, b[..., None])[..., 0]
        except np.linalg.LinAlgError:
            x = np.full(b.shape, np.nan)
        bad = ~np.isfinite(x).all(axis=1)
        if bad.any():
            fin = bad & np.isfinite(M).all(axis=(1, 2)) & np.isfinite(b).all(axis=1)
            x[bad] = 0.0
            if fin.any():
                x[fin] = np.einsum("nij,nj->ni", np.linalg.pinv(M[fin]), b[fin])
    return np.asarray(x)
