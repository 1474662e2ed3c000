"""Variable-stiffness planning: the 24-point map, the null-space maximisation, the arm study."""

import csv

import numpy as np
import pytest

from cablekit.control import maximize_stiffness, stiffness, stiffness_map
from cablekit.control.stiffness_planning import PLANNING_TARGET, StiffnessObjective
from cablekit.errors import StiffnessError
from cablekit.kinematics.ik import pose_error, target_pose


@pytest.fixture(scope="module")
def smap(arm):
    return stiffness_map(arm)


def test_map_varies_with_the_control_point(arm, smap):
    assert len(smap.ik) == len(smap.stiffness) == 24
    assert all(r.converged for r in smap.ik)
    values = smap.objective
    assert smap.best == int(np.argmax(values))
    assert values.max() / values.min() > 1.2
    # the objective is the stiffness of the IK solution, recomputed independently
    s = stiffness(arm, smap.ik[smap.best].q, 20.0)
    assert values[smap.best] == pytest.approx(s.trace_Kt, rel=1e-12)


def test_map_with_k_z_objective(arm):
    m = stiffness_map(arm, objective=StiffnessObjective.K_Z)
    assert np.allclose(m.objective, [s.k_z for s in m.stiffness])


def test_null_space_maximisation_beats_the_best_sample(arm, smap):
    start = smap.ik[smap.best].q
    mx = maximize_stiffness(arm, PLANNING_TARGET, start, max_iterations=8)
    assert mx.start_objective == pytest.approx(smap.objective[smap.best], rel=1e-12)
    assert mx.objective >= mx.start_objective
    assert mx.objective > 1.05 * mx.start_objective
    assert all(b >= a for a, b in zip(mx.history, mx.history[1:]))  # monotone ascent
    err = pose_error(arm, mx.q, target_pose(arm, PLANNING_TARGET), "tool")
    assert np.abs(err).max() <= 1e-9
    assert (np.abs(mx.q) <= arm.model.upperPositionLimit + 1e-12).all()
    assert mx.stiffness.trace_Kt == pytest.approx(mx.objective)


def test_maximise_k_z(arm, smap):
    start = smap.ik[smap.best].q
    mx = maximize_stiffness(arm, PLANNING_TARGET, start, objective="k_z", max_iterations=4)
    assert mx.objective >= smap.stiffness[smap.best].k_z


def test_bad_control_points():
    from cablekit.control.stiffness_planning import control_points

    with pytest.raises(StiffnessError, match="radius > 0"):
        control_points(24, radius=-0.1)


def test_arm_study_writes_the_design_columns(tmp_path):
    from cablekit.reproduce import arm as study

    summary = study.run(tmp_path, plots=False)
    with (tmp_path / "arm_stiffness_map.csv").open() as fh:
        rows = list(csv.reader(fh))
    expected = ["N", "cx", "cy", "cz", *[f"q{i}" for i in range(1, 9)]]
    expected += ["ee_err", "elbow_dist", "k_z", "trace_Kt", *[f"t{i}" for i in range(1, 13)]]
    assert rows[0] == expected
    assert len(rows) == 25
    data = np.array(rows[1:], dtype=float)
    assert (data[:, 12] <= 1e-6).all()  # ee_err
    assert np.allclose(data[:, 16:], 20.0)  # seed mode
    assert "7795" in summary and "2.265" in summary
    for name in ("arm_cable_space.csv", "arm_weight_test.csv", "arm_stiffness_max.csv"):
        assert (tmp_path / name).is_file()
