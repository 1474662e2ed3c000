"""Study ``tension``: its files and columns, tracking within the arm design manual's numbers."""

from pathlib import Path

import numpy as np
import pytest

from cablekit.reproduce import STUDIES, run_study
from cablekit.reproduce import tension as study


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("tension")
    return out, run_study("tension", out, plots=True)


def _read(path: Path) -> tuple[list[str], np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


def test_registered() -> None:
    assert STUDIES["tension"].module == "cablekit.reproduce.tension"


def test_files_and_columns(result) -> None:
    out, summary = result
    header, hold = _read(out / "tension_hold.csv")
    assert header == ["t", "f_ref", "f_meas", "disturbance"]
    header, steps = _read(out / "tension_steps.csv")
    assert header == ["t", "f_ref", "f_meas"]
    assert hold.shape == (5000, 4) and steps.shape == (6500, 3)
    assert (out / "tension_hold.png").stat().st_size > 10_000
    assert (out / "tension_steps.png").stat().st_size > 10_000
    np.testing.assert_allclose(np.diff(hold[:, 0]), 1e-3, atol=1e-9)
    assert set(np.unique(hold[:, 3])) == {-2.0, 0.0, 2.0}
    assert sorted(set(steps[:, 1])) == [4, 5, 6, 7, 8, 9, 10]
    assert "files: tension_hold.csv, tension_steps.csv, tension_hold.png" in summary


def test_tracking_meets_the_seed(result) -> None:
    out, _ = result
    _, hold = _read(out / "tension_hold.csv")
    t, err = hold[:, 0], hold[:, 2] - hold[:, 1]
    quiet = (t >= 1.0) & (t < 2.0)
    assert np.abs(err[quiet]).max() <= study.SEED_BAND  # sensor noise included
    for edge in (2.0, 2.5, 3.5, 4.0):  # back in the band within the seed's 0.25 s
        after = (t >= edge + study.SEED_RECOVERY) & (t < edge + 0.5)
        assert np.abs(err[after]).max() <= study.SEED_BAND
    _, steps = _read(out / "tension_steps.csv")
    t, err = steps[:, 0], steps[:, 2] - steps[:, 1]
    for j in range(1, len(study.STEP_LEVELS)):  # settled 0.1 s after each step
        start = j * study.STEP_PERIOD
        window = (t >= start + study.SEED_SETTLE) & (t < start + study.STEP_PERIOD - 1e-9)
        assert np.abs(err[window]).max() <= study.SEED_BAND


def test_summary_states_seed_and_cablekit(result) -> None:
    _, summary = result
    assert "seed: error within +-0.15 N (3.75 %), back within 0.25 s" in summary
    assert "seed: error within +-0.15 N, 0.1 s from a step to steady state" in summary
    assert "k = 51852 N/m" in summary
    assert len(summary.splitlines()) <= 20
