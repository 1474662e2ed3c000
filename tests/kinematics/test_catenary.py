import math

import numpy as np
import pytest
from numerics import central_difference_atol

from cablekit.errors import CatenaryError
from cablekit.kinematics.cables import (
    Catenary,
    Straight,
    catenary_shape,
    elastic_catenary,
    elastic_catenary_from_h,
    inelastic_catenary,
    plane_geometry,
)

W = 3.7  # [N/m], the seed's cable


@pytest.fixture
def cables():
    rng = np.random.default_rng(7)
    n = 40
    span = rng.uniform(20.0, 300.0, n)
    rise = rng.uniform(-60.0, 120.0, n)
    H = rng.uniform(300.0, 20000.0, n)
    return span, rise, H


def _fd(fun, args, k, field, step):
    x = args[k]
    plus, minus = list(args), list(args)
    plus[k], minus[k] = x + step, x - step
    return (getattr(fun(*plus), field) - getattr(fun(*minus), field)) / (2 * step)


def _fd_atol(profile, field, step):
    """Rounding bound of :func:`_fd` (tests/numerics.py) for one field and one step ``(n,)``.

    The largest intermediate of a force is the largest force of the cable; of a length,
    the larger of the length and the catenary parameter H / w.
    """
    if field in ("length", "unstretched"):
        scale = np.maximum(profile.length, profile.horizontal / W)
    else:
        scale = np.maximum(profile.tension_anchor, profile.tension_attach)
    return max(central_difference_atol(s, h) for s, h in zip(scale, step))


def _steps(span, rise, H):
    """Steps of H, span and rise: 1e-6 of H and of the chord (truncation (1e-6)^2 / 6)."""
    chord = np.hypot(span, rise)
    return [1e-6 * H, 1e-6 * chord, 1e-6 * chord]


def test_inelastic_identities(cables):
    span, rise, H = cables
    p, _ = inelastic_catenary(span, rise, W, H)
    lam = W * span / (2 * H)
    np.testing.assert_allclose(p.length**2, rise**2 + (np.sinh(lam) / lam * span) ** 2, rtol=1e-13)
    # tension difference between the ends = w * rise; vertical forces differ by the weight
    np.testing.assert_allclose(p.tension_anchor - p.tension_attach, W * rise, atol=1e-9 * H.max())
    np.testing.assert_allclose(p.v_anchor - p.v_attach, W * p.length, rtol=1e-12)
    np.testing.assert_allclose(p.tension_attach, np.hypot(H, p.v_attach), rtol=1e-14)
    # the closed form with origin at A: c2 = -asinh((w h/2H)/sinh(lam)) - lam, V_B = -H sinh(w l/H + c2)
    c2 = -np.arcsinh((W * rise / (2 * H)) / np.sinh(lam)) - lam
    np.testing.assert_allclose(p.v_attach, -H * np.sinh(W * span / H + c2), rtol=1e-10, atol=1e-9)


def test_inelastic_derivatives_match_finite_differences(cables):
    span, rise, H = cables

    def fun(h_, l_, r_):
        return inelastic_catenary(l_, r_, W, h_)[0]

    _, d = inelastic_catenary(span, rise, W, H)
    np.testing.assert_allclose(
        d.horizontal, np.broadcast_to([1.0, 0.0, 0.0], d.horizontal.shape), atol=1e-12
    )
    p = inelastic_catenary(span, rise, W, H)[0]
    steps = _steps(span, rise, H)
    for field in ("v_attach", "v_anchor", "length", "tension_attach", "tension_anchor"):
        for k in range(3):
            fd = _fd(fun, [H, span, rise], k, field, steps[k])
            an = getattr(d, field)[..., k]
            atol = _fd_atol(p, field, steps[k])
            np.testing.assert_allclose(an, fd, rtol=1e-6, atol=atol, err_msg=f"{field} d/d{k}")


def test_elastic_derivatives_match_finite_differences(cables):
    span, rise, H = cables
    ea = 2e6

    def fun(h_, l_, r_):
        return elastic_catenary_from_h(l_, r_, W, ea, h_)[0]

    p, d = elastic_catenary_from_h(span, rise, W, ea, H)
    steps = _steps(span, rise, H)
    for field in (
        "v_attach",
        "v_anchor",
        "length",
        "unstretched",
        "tension_attach",
        "tension_anchor",
    ):
        for k in range(3):
            fd = _fd(fun, [H, span, rise], k, field, steps[k])
            an = getattr(d, field)[..., k]
            atol = _fd_atol(p, field, steps[k])
            np.testing.assert_allclose(an, fd, rtol=1e-5, atol=atol, err_msg=f"{field} d/d{k}")


def test_elastic_tends_to_inelastic(cables):
    span, rise, H = cables
    p, d = inelastic_catenary(span, rise, W, H)
    errors = []
    for ea in (1e7, 1e9, 1e11, 1e13):
        pe, de = elastic_catenary_from_h(span, rise, W, ea, H)
        errors.append(np.max(np.abs(pe.v_attach - p.v_attach) / H))
        np.testing.assert_allclose(pe.unstretched, p.length, rtol=50 * H.max() / ea)
    # the difference shrinks like 1/EA
    assert errors[-1] < 1e-9 and all(b < a / 50 for a, b in zip(errors, errors[1:]))
    pe, de = elastic_catenary_from_h(span, rise, W, math.inf, H)
    np.testing.assert_array_equal(pe.v_attach, p.v_attach)


def test_elastic_from_length_inverts_from_h(cables):
    span, rise, H = cables
    for ea in (5e5, math.inf):
        pe, _ = elastic_catenary_from_h(span, rise, W, ea, H)
        pr, flex = elastic_catenary(span, rise, W, ea, pe.unstretched)
        # near-taut cables make H ill-conditioned in L0 (dH/dL0 ~ 1e8 N/m here)
        np.testing.assert_allclose(pr.horizontal, H, rtol=1e-7)
        np.testing.assert_allclose(pr.v_anchor, pe.v_anchor, rtol=1e-7, atol=1e-5)
        np.testing.assert_allclose(pr.length, pe.length, rtol=1e-12)
        assert flex.shape == span.shape + (2, 2)
    # the flexibility matrix is d(X, Z)/d(H, V): check one column by finite differences
    ea = 5e5
    pe, _ = elastic_catenary_from_h(span, rise, W, ea, H)
    pr, flex = elastic_catenary(span, rise, W, ea, pe.unstretched)
    dl = 1e-6 * span
    p1, _ = elastic_catenary(span + dl, rise, W, ea, pe.unstretched)
    p0, _ = elastic_catenary(span - dl, rise, W, ea, pe.unstretched)
    dH_dl = (p1.horizontal - p0.horizontal) / (2 * dl)
    dV_dl = (p1.v_anchor - p0.v_anchor) / (2 * dl)
    stiffness = np.linalg.inv(flex)  # d(H, V)/d(X, Z)
    np.testing.assert_allclose(stiffness[:, 0, 0], dH_dl, rtol=1e-5)
    np.testing.assert_allclose(stiffness[:, 1, 0], dV_dl, rtol=1e-5, atol=1e-3)


def test_taut_elastic_cable_shorter_than_chord():
    p, _ = elastic_catenary(100.0, 30.0, W, 1e6, 100.0)  # chord 104.4 m > L0
    assert p.horizontal > 4e4 and p.length > math.hypot(100.0, 30.0)


@pytest.mark.parametrize("ea", [math.inf, 3e5])
def test_shape_end_points_and_arc_length(cables, ea):
    span, rise, H = cables
    rng = np.random.default_rng(2)
    B = rng.uniform(-50.0, 50.0, (len(span), 3))
    ang = rng.uniform(0, 2 * np.pi, len(span))
    A = B + np.stack([span * np.cos(ang), span * np.sin(ang), rise], axis=1)
    p, _ = elastic_catenary_from_h(span, rise, W, ea, H)
    pts = catenary_shape(A, B, W, p, ea=ea, num=4001)
    assert np.abs(pts[:, 0] - A).max() <= 1e-9
    assert np.abs(pts[:, -1] - B).max() <= 1e-9
    arc = np.linalg.norm(np.diff(pts, axis=1), axis=-1).sum(axis=1)
    # a chord sum underestimates the arc by O(1/num^2)
    np.testing.assert_allclose(arc, p.length, rtol=1e-8)
    # every point lies in the cable's vertical plane
    _, _, e = plane_geometry(A, B)
    normal = np.cross(e, [0.0, 0.0, 1.0])
    assert np.abs(np.einsum("npk,nk->np", pts - B[:, None], normal)).max() <= 1e-9


def test_catenary_model_forces_and_derivatives():
    rng = np.random.default_rng(3)
    A = rng.uniform(-100, 100, (5, 6, 3)) + [0, 0, 200]
    B = rng.uniform(-5, 5, (5, 6, 3))
    span, rise, e = plane_geometry(A, B)
    H = rng.uniform(1e3, 1e4, (5, 6))
    p = H * np.hypot(span, rise) / span  # the chord tension [N]
    for ea in (math.inf, 1e6):
        model = Catenary(np.full(6, W), ea)
        s = model.state(A, B, p)
        assert s.valid.all()
        # the parameter is the chord tension: the horizontal tension is p span / chord
        np.testing.assert_allclose(s.horizontal, H, rtol=1e-14)
        np.testing.assert_allclose(s.force[..., :2], H[..., None] * e[..., :2], rtol=1e-13)
        ref, _ = elastic_catenary_from_h(span, rise, W, ea, H)
        np.testing.assert_allclose(s.force[..., 2], ref.v_attach, rtol=1e-12)
        np.testing.assert_allclose(s.anchor_tension, ref.tension_anchor, rtol=1e-12)
        np.testing.assert_allclose(s.unstretched, ref.unstretched, rtol=1e-12)
        # the force on B has horizontal part H e and tension |F|
        np.testing.assert_allclose(np.linalg.norm(s.force, axis=-1), s.tension, rtol=1e-13)
        np.testing.assert_allclose(np.linalg.norm(s.anchor_force, axis=-1), s.anchor_tension)
        # the cable's weight: F_B + F_A = -(weight) z ... forces of the cable on its ends
        weight = W * s.unstretched
        np.testing.assert_allclose((s.force + s.anchor_force)[..., 2], -weight, rtol=1e-9)
        np.testing.assert_allclose((s.force + s.anchor_force)[..., :2], 0.0, atol=1e-9)
        # rounding of the largest force over the step; truncation (1e-3 / 1e3 N)^2 / 6
        eps = 1e-3
        atol = central_difference_atol(np.abs(s.anchor_tension).max(), eps)
        sp_, sm_ = model.state(A, B, p + eps), model.state(A, B, p - eps)
        np.testing.assert_allclose(s.dforce, (sp_.force - sm_.force) / (2 * eps), atol=atol)
        np.testing.assert_allclose(
            s.danchor_force, (sp_.anchor_force - sm_.anchor_force) / (2 * eps), atol=atol
        )
        np.testing.assert_allclose(s.dtension, (sp_.tension - sm_.tension) / (2 * eps), atol=atol)
        np.testing.assert_allclose(
            s.danchor_tension, (sp_.anchor_tension - sm_.anchor_tension) / (2 * eps), atol=atol
        )
        pts = model.shape(A, B, p, num=11)
        assert pts.shape == (5, 6, 11, 3)
        np.testing.assert_allclose(pts[..., 0, :], A, atol=1e-9)
        np.testing.assert_allclose(pts[..., -1, :], B, atol=1e-9)


def test_straight_model():
    A = np.array([[3.0, 4.0, 12.0]])
    B = np.zeros((1, 3))
    s = Straight().state(A, B, np.array([13.0]))
    np.testing.assert_allclose(s.force, [[3.0, 4.0, 12.0]])
    np.testing.assert_allclose(s.horizontal, [5.0])
    np.testing.assert_allclose(s.length, [13.0])


def test_bad_input_names_cable_and_values():
    names = ["c1", "c2"]
    with pytest.raises(CatenaryError, match=r"cable 'c2': span must be > 0.*span = 0.0"):
        inelastic_catenary([10.0, 0.0], [1.0, 1.0], W, [100.0, 100.0], names)
    with pytest.raises(CatenaryError, match=r"cable 'c1': H must be > 0.*H = -5.0"):
        inelastic_catenary([10.0, 10.0], [1.0, 1.0], W, [-5.0, 100.0], names)
    with pytest.raises(CatenaryError, match=r"cable 'c2': rise is not a finite number.*nan"):
        inelastic_catenary([10.0, 10.0], [1.0, np.nan], W, [100.0, 100.0], names)
    with pytest.raises(
        CatenaryError, match=r"L0 must exceed the chord.*L0 = 10.0, chord = 10.0498"
    ):
        elastic_catenary(10.0, 1.0, W, math.inf, 10.0, ["c1"])
    with pytest.raises(CatenaryError, match=r"cable 'c1': unit weight 0.0 N/m is not valid"):
        Catenary([0.0, 1.0], names=names)
    with pytest.raises(CatenaryError, match=r"H is too small"):
        inelastic_catenary(1000.0, 0.0, W, 1.0)
