"""Heavy cables: the inelastic catenary and the elastic (Irvine) catenary.

Every function works in the vertical plane of one cable, with the lower end
B (the platform attachment) at the origin, x horizontal toward the upper end
A (the anchor, the winch end) and z up: the span ``l >= 0`` is the horizontal
distance from B to A and the rise ``h`` the height of A above B (any sign);
``c = sqrt(l^2 + h^2)`` is the chord. ``w`` is the cable's weight per unit
length [N/m], ``H`` the horizontal component of the tension (constant along
the cable) [N], ``V_B`` the vertical force the cable exerts on B (upward
positive) and ``V_A`` the vertical force the anchor exerts on the cable [N];
the cable weighs ``V_A - V_B``.

The parameter of :class:`Catenary` is the *chord tension* ``p = H c / l``
[N]. With ``lambda = w l / (2 H) = w c / (2 p)`` it stays finite as the
span goes to 0, where the catenary tends to a straight cable hanging
vertically (H = 0). The inelastic catenary in a form regular at H = 0, with
``K = w h / (2 sinh(lambda))`` (= H a in the classical form) and
``S = sqrt(H^2 + K^2)``:

    V_B = K cosh(lambda) - S sinh(lambda),  V_A = K cosh(lambda) + S sinh(lambda)
    T_B = S cosh(lambda) - K sinh(lambda),  T_A = S cosh(lambda) + K sinh(lambda)
    L = (2 / w) S sinh(lambda),  T_A - T_B = w h,  L^2 = h^2 + (sinh(lambda)/lambda)^2 l^2

The end whose two terms nearly cancel is computed from the products
``V_A V_B = K^2 - H^2 sinh^2(lambda)`` and ``T_A T_B = K^2 + H^2 cosh^2(lambda)``,
and a cable whose anchor is below its attachment (h < 0) is solved as its
mirror image (rise -h, ends swapped). ``lambda > 300`` is a slack cable
(exponentially long): such entries are not valid.

Elastic (Irvine) catenary of unstretched length L0 and axial stiffness EA,
with V = V_A, V_B = V - w L0, T = sqrt(H^2 + V^2):

    X = H L0/EA + (H/w) [asinh(V/H) - asinh(V_B/H)]
    Z = (L0/EA)(V - w L0/2) + (T_A - T_B)/w

For a given chord tension, H = p l / c and X / H = c / p: the X equation
divided by H stays regular as H -> 0, with ``asinh(V/H) - asinh(V_B/H) =
log((V + T_A) / (V_B + T_B))`` and ``T_A - T_B = w L0 (V + V_B) / (T_A + T_B)``.
:func:`catenary_from_chord_tension` solves (V_B, L0) by Newton on that
system (unknowns ``log(V_B + T_B)`` and L0, so every iterate is a cable) with
the exact Jacobian; entries that do not converge are reported, not raised.
:func:`elastic_catenary_from_h` is the same solve for a given H, and
:func:`elastic_catenary` solves (H, V_A) from (l, h, L0) by Newton on the
exact flexibility Jacobian. Every function is vectorised over broadcastable
arrays (cables x samples) and returns analytic derivatives.
"""

from cablekit.kinematics.cables.catenary.chord_tension import (
    catenary_from_chord_tension,
    elastic_catenary_from_h,
)
from cablekit.kinematics.cables.catenary.model import Catenary
from cablekit.kinematics.cables.catenary.profile import (  # noqa: F401  (the limits, as before)
    CHORD_RESIDUAL_TOL,
    CHORD_STEP_TOL,
    NEWTON_ITERATIONS,
    NEWTON_TOL,
    SLACK_LAMBDA,
    CatenaryDerivatives,
    CatenaryProfile,
)
from cablekit.kinematics.cables.catenary.scaled import LAMBDA_SERIES, inelastic_catenary  # noqa: F401
from cablekit.kinematics.cables.catenary.shape import catenary_shape, plane_geometry
from cablekit.kinematics.cables.catenary.unstretched import elastic_catenary

__all__ = [
    "Catenary",
    "CatenaryDerivatives",
    "CatenaryProfile",
    "catenary_from_chord_tension",
    "catenary_shape",
    "elastic_catenary",
    "elastic_catenary_from_h",
    "inelastic_catenary",
    "plane_geometry",
]
