"""The ``forward`` study: its files, and the numbers they hold."""

import csv
import json

import numpy as np
import pytest

from cablekit.reproduce import run_study


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("forward")
    run_study("forward", out, plots=False)
    return out, json.loads((out / "forward_summary.json").read_text())


def _table(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_round_trip_returns_the_circle(study):
    out, _ = study
    header, rows = _table(out / "forward_roundtrip.csv")
    assert header == ["t", "model", "pose_error_m", "angle_error_rad", "tension_error"]
    for model in (0.0, 1.0):  # straight, catenary
        mine = rows[rows[:, 1] == model]
        assert len(mine) == 629
        assert mine[:, 2].max() <= 1e-9 and mine[:, 3].max() <= 1e-9 and mine[:, 4].max() <= 1e-8


def test_open_loop_cdpr6_leaves_the_unstable_circle_at_the_predicted_rate(study):
    out, summary = study
    header, rows = _table(out / "forward_sim_cdpr6.csv")
    err = rows[:, header.index("position_error_m")]
    assert err[0] < 1e-9 and err.max() > 0.1  # starts on the circle, leaves it
    rates = summary["cdpr6_open_loop"]
    predicted = rates["growth_rate_predicted_per_s"]
    assert predicted > 1.0
    assert abs(rates["growth_rate_simulated_per_s"] - predicted) < 0.25 * predicted


def test_cogiro8_tracks_and_arm8_settles_to_the_statics(study):
    out, summary = study
    header, rows = _table(out / "forward_sim_cogiro8.csv")
    assert rows[:, 1].max() < 0.1  # open loop on a stable robot: centimetres, not metres
    header, rows = _table(out / "forward_arm8.csv")
    assert header == ["t", "tip_z_m", "sag_m"]
    arm = summary["arm8_tip_load"]
    assert abs(arm["sag_simulated_m"] - arm["sag_weight_test_m"]) < 1e-6
    assert arm["sag_weight_test_m"] > 1e-3
    assert summary["cdpr6_roundtrip_catenary"]["unstable_equilibria"] == 629
