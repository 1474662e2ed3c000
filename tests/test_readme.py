"""The README's Python tour runs, and it is as short as the README promises."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_tour_runs() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) == 1
    namespace: dict[str, object] = {}
    exec(compile(blocks[0], str(README), "exec"), namespace)
    sol, k, move, cdpr = (namespace[n] for n in ("sol", "k", "move", "cdpr"))
    assert sol.feasible.all() and sol.reason(0) == ""  # type: ignore[attr-defined]
    assert sol.tensions.shape == (101, 6)  # type: ignore[attr-defined]
    lo, hi = cdpr.tension_bounds  # type: ignore[attr-defined]
    assert (sol.tensions >= lo - 1e-6).all() and (sol.tensions <= hi + 1e-6).all()  # type: ignore[attr-defined]
    assert k.k_z > 0  # type: ignore[attr-defined]
    assert move.p[-1] == 0.010  # type: ignore[attr-defined]
    assert np.isclose(move.v.max(), 0.004)  # type: ignore[attr-defined]


def test_readme_is_short_and_shows_the_install() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    assert "pip install ." in text and "make demo" in text and "make test" in text
    tour = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    assert len(tour.strip().splitlines()) <= 22
