"""CableModel.scaled_tensions: the closed forms agree with scaled, and only where they apply."""

import numpy as np

from cablekit.kinematics.cables import CableModel, Elastic, Straight


def _cables():
    rng = np.random.default_rng(3)
    A, B = rng.normal(size=(5, 3)) * 4.0, rng.normal(size=(5, 3))
    d = A - B
    length = np.sqrt(np.einsum("mk,mk->m", d, d))
    return A, B, d / length[:, None], length, rng.uniform(1.0, 900.0, 5)


def test_straight_and_elastic_closed_forms_are_scaled_bit_for_bit():
    A, B, u, length, t = _cables()
    elastic = Elastic([2e5, 1e5, 3e4, 8e4, 5e5], [0.0, 8.0, 30.0, 0.0, 2.0], 0.5)
    for model in (Straight(), elastic):
        state = model.scaled(Straight().state(A, B, 1.0), t)
        got = model.scaled_tensions(u, length, t)
        assert got is not None
        want = (state.tension, state.anchor_tension, state.horizontal, state.unstretched)
        for x, y in zip(got, want, strict=True):
            np.testing.assert_array_equal(x, y)


def test_a_class_that_overrides_scaled_alone_has_no_closed_forms():
    class Doubled(Straight):
        name = "doubled_closed_forms_test"

        def scaled(self, unit, tension):
            state = super().scaled(unit, tension)
            return state._replace(tension=2 * state.tension)

    class Both(Doubled):
        name = "both_closed_forms_test"

        def scaled_tensions(self, direction, length, tension):
            return Straight.scaled_tensions(self, direction, length, 2 * tension)

    class Inherits(Elastic):
        name = "inherits_closed_forms_test"

    _, _, u, length, t = _cables()
    assert Doubled().scaled_tensions(u, length, t) is None
    assert Both().scaled_tensions(u, length, t) is not None
    assert Inherits.scaled_tensions is Elastic.scaled_tensions is Straight.scaled_tensions
    assert CableModel.scaled_tensions(Straight(), u, length, t) is None
