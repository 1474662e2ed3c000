"""Every public batch result reports per sample in one shape: ``status`` codes and ``reason(k)``."""

import numpy as np
import pytest

import cablekit
from cablekit.control import (
    ForwardStatus,
    InverseDynamicsStatus,
    SimulationStatus,
    TensionDistributor,
    TensionStatus,
    forward_kinematics,
    inverse_dynamics,
    simulate,
    workspace,
)
from cablekit.outcomes import Reasons


def _results():
    cog = cablekit.load_robot("cogiro8")
    q = np.tile(cog.neutral(), (3, 1))
    a = np.zeros((3, cog.nv))
    a[1, 2] = 1e4  # one sample no tension in the bounds can lift
    bad_pose = q.copy()
    bad_pose[1, 0] = np.nan  # the workspace rates a NaN pose as a sample
    held = inverse_dynamics(cog, cog.neutral(), 0, 0, "elastic")
    lengths = np.tile(held.unstretched[0], (2, 1))
    lengths[1, 0] = -1.0  # one bad sample
    w = np.tile(np.r_[0.0, 0.0, 3000.0, 0.0, 0.0, 0.0], (2, 1))
    w[1, 2] = 1e9  # infeasible
    t = np.arange(0.0, 0.01, 1e-3)
    return {
        "inverse dynamics": (inverse_dynamics(cog, q, 0, a), InverseDynamicsStatus),
        "forward kinematics": (
            forward_kinematics(cog, lengths, cable_model="elastic"),
            ForwardStatus,
        ),
        "tension distribution": (
            TensionDistributor(8, 100.0, 5000.0).solve(
                np.stack([cog.wrench_matrix(cog.neutral())] * 2), w
            ),
            TensionStatus,
        ),
        "workspace": (workspace.evaluate(cog, bad_pose), workspace.Status),
        "simulation": (
            simulate(cog, t, held.unstretched[0], cog.neutral(), cable_model="elastic"),
            SimulationStatus,
        ),
    }


@pytest.mark.parametrize(
    "name",
    ["inverse dynamics", "forward kinematics", "tension distribution", "workspace", "simulation"],
)
def test_batch_results_have_status_and_reason(name):
    result, status_enum = _results()[name]
    status = np.asarray(result.status)
    assert status.dtype == np.int8 and status.ndim == 1
    for k, code in enumerate(status):
        status_enum(int(code))  # every code is one of the enum's
        reason = result.reason(k)
        assert isinstance(reason, str)
        if code == 0:
            assert reason == ""
    if name != "simulation":  # a batch with a bad sample: it failed alone, with a reason
        assert status[0] == 0 and status[1] != 0 and result.reason(1) != ""


def test_reasons_are_a_list_and_callable():
    reasons = Reasons(["", "cable 'c1' needs 5120 N > 5000 N"])
    assert reasons(1) == reasons[1] and list(reasons) == ["", "cable 'c1' needs 5120 N > 5000 N"]
