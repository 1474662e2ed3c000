"""The catenary functions' named results and the limits of their solves."""

from __future__ import annotations

from typing import NamedTuple

from cablekit.arrays import FloatArray

#: lambda = w c / (2 p) above which a cable is slack (exponentially long) [-].
SLACK_LAMBDA = 300.0
#: lambda below which p is taken as infinite (no finite catenary) [-].
_LAMBDA_FLOOR = 1e-150
#: Relative tolerance of the Newton solve of :func:`elastic_catenary` [-].
NEWTON_TOL = 1e-14
#: Iteration cap of the elastic Newton solves.
NEWTON_ITERATIONS = 60
#: Last step of the chord-tension solve: |d log(V_B + T_B)| and |d L0| / L0 [-]
#: (Newton's error after a step is about the step squared).
CHORD_STEP_TOL = 1e-8
#: Residual accepted after the chord-tension solve, relative to c/p and c [-].
CHORD_RESIDUAL_TOL = 1e-10
#: Bound on one Newton step of log(V_B + T_B) [-] (the solve's safeguard).
_MAX_LOG_STEP = 4.0


class CatenaryProfile(NamedTuple):
    """End forces and lengths of catenaries (arrays of one broadcast shape).

    Attributes:
        horizontal: Horizontal tension H [N].
        v_attach: Vertical force of the cable on the lower end B, up positive [N].
        v_anchor: Vertical force of the anchor on the cable at A, up positive [N].
        tension_attach: Tension at B, sqrt(H^2 + V_B^2) [N].
        tension_anchor: Tension at A, sqrt(H^2 + V_A^2) [N].
        length: Arc length (stretched, for an elastic cable) [m].
        unstretched: Unstretched length L0 (equals ``length`` when inelastic) [m].
    """

    horizontal: FloatArray
    v_attach: FloatArray
    v_anchor: FloatArray
    tension_attach: FloatArray
    tension_anchor: FloatArray
    length: FloatArray
    unstretched: FloatArray


class CatenaryDerivatives(NamedTuple):
    """Derivatives with respect to a parameter triple, stacked on a last axis of 3.

    The triple is (H, l, h) for the functions given H and (p, l, h) for
    :func:`catenary_from_chord_tension`; units below are for (H or p, l, h).

    Attributes:
        v_attach: d V_B / d(., l, h) [-, N/m, N/m].
        v_anchor: d V_A / d(., l, h) [-, N/m, N/m].
        length: d L / d(., l, h) [m/N, -, -] (stretched arc length).
        unstretched: d L0 / d(., l, h) [m/N, -, -].
        tension_attach: d T_B / d(., l, h) [-, N/m, N/m].
        tension_anchor: d T_A / d(., l, h) [-, N/m, N/m].
        horizontal: d H / d(., l, h) [-, N/m, N/m].
    """

    v_attach: FloatArray
    v_anchor: FloatArray
    length: FloatArray
    unstretched: FloatArray
    tension_attach: FloatArray
    tension_anchor: FloatArray
    horizontal: FloatArray
