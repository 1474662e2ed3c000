"""The catenary in chord tension p = H c / l: regular down to a vertical cable (span 0)."""

import math

import numpy as np
import pytest

from cablekit.errors import CatenaryError
from cablekit.kinematics.cables import Catenary, catenary_shape
from cablekit.kinematics.cables import catenary as catenary_module
from cablekit.kinematics.cables.catenary import catenary_from_chord_tension, irvine
from cablekit.robots.spec import Cable

W = 3.7  # [N/m], the seed's cable
EAS = (math.inf, 2e5, 2.8e4)  # [N]
SPANS = np.array([1e-1, 1e-3, 1e-6, 1e-9, 0.0])  # [m], toward a vertical cable
FIELDS = ("tension_attach", "tension_anchor", "length", "unstretched", "v_attach", "v_anchor")


def _random_cases(n, w, seed):
    rng = np.random.default_rng(seed)
    span = np.exp(rng.uniform(np.log(0.01), np.log(300.0), n))  # [m]
    rise = rng.uniform(-60.0, 120.0, n)  # [m]
    p = np.exp(rng.uniform(np.log(50.0), np.log(2e4), n))  # [N]
    return span, rise, np.full(n, w), p


def test_regular_form_equals_the_classical_h_form():
    span, rise, w, p = _random_cases(400, W, 1)
    chord = np.hypot(span, rise)
    prof, _, valid = catenary_from_chord_tension(span, rise, w, math.inf, p)
    assert valid.all()
    # the textbook catenary in H: lambda = w l / 2H, mu = asinh(w h / (2 H sinh(lambda)))
    H = p * span / chord
    lam = W * span / (2 * H)
    mu = np.arcsinh(W * rise / (2 * H * np.sinh(lam)))
    np.testing.assert_allclose(prof.horizontal, H, rtol=1e-14)
    np.testing.assert_allclose(prof.tension_attach, H * np.cosh(mu - lam), rtol=1e-11)
    np.testing.assert_allclose(prof.tension_anchor, H * np.cosh(mu + lam), rtol=1e-11)
    np.testing.assert_allclose(prof.length, 2 * H / W * np.cosh(mu) * np.sinh(lam), rtol=1e-11)
    # the vertical forces: relative to the tension (one of them may be near 0)
    np.testing.assert_allclose(
        prof.v_attach / prof.tension_attach, np.tanh(mu - lam), rtol=1e-11, atol=1e-11
    )
    np.testing.assert_allclose(
        prof.v_anchor / prof.tension_anchor, np.tanh(mu + lam), rtol=1e-11, atol=1e-11
    )


@pytest.mark.parametrize("rise", [30.0, -30.0, 0.5])
@pytest.mark.parametrize("ea", EAS)
@pytest.mark.parametrize("w", [W, 0.1])
def test_span_zero_is_the_limit_of_span_to_zero(rise, ea, w):
    for p in (50.0, 2e3, 2e4):
        prof, der, valid = catenary_from_chord_tension(SPANS, rise, w, ea, p)
        assert valid.all()
        for field in FIELDS:
            value = getattr(prof, field)
            err = np.abs(value[:-1] - value[-1]) / np.abs(value[-1])
            # the difference vanishes with the span (like span^2) and is below 1e-9 at 1e-9 m
            assert err[-1] <= 1e-9, (field, p, err)
            assert np.all(np.diff(err) <= 1e-15), (field, p, err)
        # H e = p (A - B)_xy / c: the horizontal force goes to 0 like the span
        np.testing.assert_allclose(prof.horizontal, p * SPANS / np.hypot(SPANS, rise), rtol=1e-14)
        # d/dp, against its natural size: 1 for forces, c/p [m/N] for lengths
        for field, size in (("v_attach", 1.0), ("v_anchor", 1.0), ("unstretched", abs(rise) / p)):
            d = getattr(der, field)[:, 0]
            assert abs(d[-2] - d[-1]) <= 1e-9 * max(abs(d[-1]), size), (field, p)


@pytest.mark.parametrize("ea", EAS)
def test_state_forces_are_continuous_at_span_zero(ea):
    model = Catenary([W, 0.1], ea)
    B = np.zeros((len(SPANS), 2, 3))
    A = np.stack([SPANS * 0.6, SPANS * 0.8, np.full(len(SPANS), 12.0)], axis=-1)[:, None, :]
    A = np.broadcast_to(A, B.shape) + [[0.0, 0.0, 0.0], [0.0, 0.0, -20.0]]  # rise 12 m, -8 m
    p = np.array([400.0, 150.0])  # [N]
    s = model.state(A, B, p)
    assert s.valid.all()
    for field in ("force", "anchor_force", "dforce", "danchor_force"):
        f = getattr(s, field)
        err = np.linalg.norm(f[:-1] - f[-1], axis=-1) / np.linalg.norm(f[-1], axis=-1)
        assert err[-1].max() <= 1e-9, (field, err)
        assert err[0].max() >= 1e-4  # a 10 cm span is clearly different: the test can fail
    # at span 0 the forces are vertical
    np.testing.assert_array_equal(s.force[-1, :, :2], 0.0)
    np.testing.assert_array_equal(s.horizontal[-1], 0.0)


@pytest.mark.parametrize("ea", EAS)
@pytest.mark.parametrize("rise", [25.0, -25.0])
def test_vertical_cable_is_the_hanging_straight_cable(ea, rise):
    p = np.array([20.0, 300.0, 5e3, 2e4])  # [N]
    prof, _, valid = catenary_from_chord_tension(0.0, rise, W, ea, p)
    assert valid.all()
    L0, L = prof.unstretched, prof.length
    np.testing.assert_array_equal(prof.horizontal, 0.0)
    # the end whose cable hangs below it carries the weight of the cable
    upper, lower = (
        (prof.tension_anchor, prof.tension_attach)
        if rise > 0
        else (prof.tension_attach, prof.tension_anchor)
    )
    np.testing.assert_allclose(upper - lower, W * L0, rtol=1e-12)
    sign = math.copysign(1.0, rise)
    np.testing.assert_allclose(prof.v_attach, sign * prof.tension_attach, rtol=1e-15)
    np.testing.assert_allclose(prof.v_anchor, sign * prof.tension_anchor, rtol=1e-15)
    np.testing.assert_allclose(L, abs(rise), rtol=1e-12)  # Z = L = |h|
    inv_ea = 0.0 if math.isinf(ea) else 1.0 / ea
    # a hanging elastic cable stretches under the lower tension plus its own weight
    np.testing.assert_allclose(L, L0 + (lower * L0 + W * L0**2 / 2) * inv_ea, rtol=1e-12)
    if math.isinf(ea):
        # closed form in p: lambda = w |h| / 2p, T_lower = w |h| / (exp(2 lambda) - 1)
        lam = W * abs(rise) / (2 * p)
        np.testing.assert_allclose(lower, W * abs(rise) / np.expm1(2 * lam), rtol=1e-12)


@pytest.mark.parametrize("ea", EAS)
@pytest.mark.parametrize("w", [W, 0.1])
def test_chord_tension_derivatives_match_finite_differences(ea, w):
    span, rise, wv, p = _random_cases(200, w, 11)
    prof, der, valid = catenary_from_chord_tension(span, rise, wv, ea, p)
    assert valid.all()
    chord = np.hypot(span, rise)
    x = [p, span, rise]
    scale = [p, span, chord]  # a relative change of each input
    steps = [1e-6 * s for s in scale]
    for k in range(3):
        plus, minus = list(x), list(x)
        plus[k], minus[k] = x[k] + steps[k], x[k] - steps[k]
        fp, _, vp = catenary_from_chord_tension(plus[1], plus[2], wv, ea, plus[0])
        fm, _, vm = catenary_from_chord_tension(minus[1], minus[2], wv, ea, minus[0])
        assert vp.all() and vm.all()
        for field in (*FIELDS, "horizontal"):
            fd = (getattr(fp, field) - getattr(fm, field)) / (2 * steps[k])
            an = getattr(der, field)[:, k]
            # sensitivities to a relative change of the input, against the largest of them
            size = np.max([np.abs(getattr(der, field)[:, j]) * scale[j] for j in range(3)], axis=0)
            size = np.maximum(
                size, 1e-9 * (chord if "length" in field or "stretched" in field else p)
            )
            err = np.abs(an - fd) * scale[k] / size
            assert err.max() <= 1e-7, (field, k, err.max(), int(err.argmax()))


def test_invalid_entries_are_reported_not_raised():
    model = Catenary([W, W, W, W, W, W], 2e5)
    A = np.array([[0.0, 0, 10], [0, 0, 10], [5, 0, 10], [np.nan, 0, 10], [3, 4, 10], [0, 0, 0]])
    B = np.zeros((6, 3))
    # slack (w c / 2p > 300), p < 0, p NaN, point NaN, valid, A == B
    p = np.array([W * 10.0 / 600.0 * 0.99, 100.0, -3.0, 100.0, 100.0, 100.0])
    p[2] = np.nan
    p[1] = -3.0
    s = model.state(A, B, p)
    np.testing.assert_array_equal(s.valid, [False, False, False, False, True, False])
    for field in s._fields:
        value = getattr(s, field)
        if field != "valid":
            assert np.isnan(value[~s.valid]).all(), field
            assert np.isfinite(value[s.valid]).all(), field
    # each entry is what it would be alone: one bad sample changes no other
    alone = Catenary([W], 2e5).state(A[4:5], B[4:5], p[4:5])
    for field in s._fields:
        np.testing.assert_allclose(getattr(s, field)[4:5], getattr(alone, field), rtol=1e-14)


def test_minimum_parameter_is_the_slack_limit():
    model = Catenary([W, 0.1])
    A = np.array([[[3.0, 4.0, 12.0], [0.0, 0.0, 7.0]]])
    B = np.zeros((1, 2, 3))
    floor = model.minimum_parameter(A, B)
    np.testing.assert_allclose(floor, [[W * 13.0 / 600.0, 0.1 * 7.0 / 600.0]], rtol=1e-15)
    assert model.state(A, B, floor * 1.001).valid.all()
    assert not model.state(A, B, floor * 0.999).valid.any()
    # the start of inverse dynamics is the weightless tension itself
    np.testing.assert_array_equal(model.parameter_from_tension(A, B, [[5.0, 6.0]]), [[5.0, 6.0]])


def test_elastic_non_convergence_is_an_invalid_entry(monkeypatch):
    span, rise = np.array([80.0, 50.0]), np.array([30.0, 10.0])
    monkeypatch.setattr(irvine, "NEWTON_ITERATIONS", 1)  # the chord-tension solve
    _, _, valid = catenary_from_chord_tension(span, rise, W, [2.8e4, math.inf], 2e3)
    np.testing.assert_array_equal(valid, [False, True])  # an inextensible entry starts exact
    model = Catenary([W, W], [2.8e4, math.inf])
    A = np.stack([span, np.zeros(2), rise], axis=-1)
    s = model.state(A, np.zeros((2, 3)), 2e3)
    np.testing.assert_array_equal(s.valid, [False, True])
    with pytest.raises(CatenaryError, match=r"cable 'c1': the elastic catenary for this H did not"):
        catenary_module.elastic_catenary_from_h(span, rise, W, 2.8e4, 500.0, ["c1", "c2"])


def test_bad_input_raises_in_the_direct_function():
    with pytest.raises(CatenaryError, match=r"cable 'c2': span must be >= 0.*span = -1.0"):
        catenary_from_chord_tension([1.0, -1.0], 2.0, W, math.inf, 10.0, ["c1", "c2"])
    with pytest.raises(CatenaryError, match=r"unit_weight must be > 0.*unit_weight = 0.0"):
        catenary_from_chord_tension(1.0, 2.0, 0.0, math.inf, 10.0)
    with pytest.raises(CatenaryError, match=r"ea must be > 0.*ea = -5.0"):
        catenary_from_chord_tension(1.0, 2.0, W, -5.0, 10.0)
    with pytest.raises(CatenaryError, match=r"rise is not a finite number"):
        catenary_from_chord_tension(1.0, np.nan, W, math.inf, 10.0)
    # p is the solver's unknown: a bad p is an invalid entry, not an error
    _, _, valid = catenary_from_chord_tension(1.0, 2.0, W, math.inf, [-1.0, 0.0, np.nan, 10.0])
    np.testing.assert_array_equal(valid, [False, False, False, True])


@pytest.mark.parametrize("ea", EAS)
def test_shape_of_a_vertical_and_a_near_vertical_cable(ea):
    model = Catenary([W, W], ea)
    B = np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
    A = B + [[0.0, 0.0, 20.0], [0.0, 0.0, -20.0]]
    pts = model.shape(A, B, [300.0, 300.0], num=41)
    np.testing.assert_allclose(pts[:, 0], A, atol=1e-9)
    np.testing.assert_allclose(pts[:, -1], B, atol=1e-9)
    np.testing.assert_array_equal(pts[..., :2], np.broadcast_to(B[:, None, :2], (2, 41, 2)))
    assert np.all(np.diff(pts[0, :, 2]) < 0) and np.all(np.diff(pts[1, :, 2]) > 0)
    # a 1 um span: the same points to 1e-9 m
    near = model.shape(A + [1e-6, 0.0, 0.0], B, [300.0, 300.0], num=41)
    np.testing.assert_allclose(near, pts, atol=1e-6 + 1e-9)
    np.testing.assert_allclose(near[..., 2], pts[..., 2], atol=1e-9)
    prof, valid = model.profile(A, B, [300.0, 300.0])
    assert valid.all()
    arc = np.linalg.norm(np.diff(catenary_shape(A, B, W, prof, ea, 11), axis=1), axis=-1)
    np.testing.assert_allclose(arc.sum(axis=1), prof.length, rtol=1e-12)


def test_model_from_spec_cables():
    cables = [
        Cable(name="left", route=("a", "b"), unit_weight=W, ea=2e5),
        Cable(name="right", route=("c", "d"), unit_weight=0.1),
    ]
    model = Catenary.from_cables(cables)
    assert model.names == ["left", "right"] and not Catenary.multi_span
    np.testing.assert_array_equal(model.unit_weight, [W, 0.1])
    np.testing.assert_array_equal(model.ea, [2e5, math.inf])


def test_fast_inelastic_path_equals_the_general_one():
    """Catenary.state's few-operation path for proper inelastic cables: same numbers."""
    import cablekit
    from cablekit.kinematics.cables import Catenary

    robot = cablekit.load_robot("cdpr6")
    rng = np.random.default_rng(11)
    q = np.tile(robot.neutral(), (20, 1))
    q[:, :3] += rng.normal(0, [30, 30, 20], (20, 3))
    geo = robot.platform_geometry(q)
    anchor = np.broadcast_to(geo.anchor, geo.attach.shape)
    p = rng.uniform(500.0, 5e4, (20, 6))
    model = Catenary.from_cables(robot.cables)
    w = np.broadcast_to(model.unit_weight, p.shape)
    d = anchor - geo.attach
    assert model._fast_entries(d, p, w).all()
    general = model._general_state(d, p, w)
    for rows in (
        [model._inelastic_state(d[k], p[k], w[k]) for k in range(3)],
        [model._inelastic_floats(d[k], p[k], w[k]) for k in range(3)],
    ):
        for k, fast in enumerate(rows):
            for field in fast._fields:
                np.testing.assert_allclose(
                    getattr(fast, field), getattr(general, field)[k], rtol=1e-13, atol=1e-9
                )
    # slack or upside-down cables are not for the fast path
    assert not model._fast_entries(d, np.full((20, 6), 1e-3), w).any()
    assert not model._fast_entries(-d, p, w).any()
    # a batch mixing both: every entry equals the entry computed alone, bit for bit
    p_mixed = p.copy()
    p_mixed[::3, 2] = 1e-3  # slack: the general path
    batch = model.state(anchor, geo.attach, p_mixed)
    for k in range(20):
        alone = model.state(anchor[k : k + 1], geo.attach[k : k + 1], p_mixed[k : k + 1])
        for field in batch._fields:
            np.testing.assert_array_equal(getattr(batch, field)[k], getattr(alone, field)[0])
