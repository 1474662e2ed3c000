"""Tension bounds: the ground check of plain numbers and the robot's check that uses it."""

import numpy as np
import pytest

from cablekit import validate
from cablekit.errors import TensionBoundsError


def test_cable_bounds_broadcasts_numbers_to_every_cable():
    lo, hi = validate.cable_bounds((1.0, [5.0, 6.0, 7.0]), ["a", "b", "c"])
    np.testing.assert_array_equal(lo, [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(hi, [5.0, 6.0, 7.0])


def test_cable_bounds_names_the_owner_and_the_cable():
    with pytest.raises(TensionBoundsError, match=r"^rig: cable 'b': t_min = 9.0 N > t_max = 6.0 N"):
        validate.cable_bounds(([1.0, 9.0], 6.0), ["a", "b"], "rig")
    with pytest.raises(
        TensionBoundsError, match=r"^cable 'a': bounds \(1.0, inf\) N are not valid"
    ):
        validate.cable_bounds((1.0, np.inf), ["a", "b"], finite_max=True)
    with pytest.raises(TensionBoundsError, match=r"each a number or 2 numbers \[N\]; got 'x'"):
        validate.cable_bounds("x", ["a", "b"])  # type: ignore[arg-type]


def test_robot_check_tension_bounds(cdpr):
    assert cdpr.check_tension_bounds(None) is cdpr.tension_bounds
    lo, hi = cdpr.check_tension_bounds((10.0, 5e4))
    np.testing.assert_array_equal(lo, np.full(6, 10.0))
    np.testing.assert_array_equal(hi, np.full(6, 5e4))
    with pytest.raises(TensionBoundsError, match=r"^cdpr6: cable 'c1': bounds \(10.0, inf\) N"):
        cdpr.check_tension_bounds((10.0, np.inf), finite_max=True)


def test_validate_tension_bounds_is_a_deprecated_alias(cdpr):
    with pytest.warns(DeprecationWarning, match=r"robot.check_tension_bounds"):
        lo, hi = validate.tension_bounds(cdpr, (10.0, 5e4))
    expected = cdpr.check_tension_bounds((10.0, 5e4))
    np.testing.assert_array_equal(lo, expected[0])
    np.testing.assert_array_equal(hi, expected[1])
