"""The README's Python snippets run, in order, in one namespace."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_snippets_run() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks
    from cablekit.kinematics.cables import CABLE_MODELS

    models = dict(CABLE_MODELS)
    namespace: dict[str, object] = {}
    try:
        for block in blocks:
            exec(compile(block, str(README), "exec"), namespace)
    finally:  # the README registers a model of its own
        CABLE_MODELS.clear()
        CABLE_MODELS.update(models)
    lossy = namespace["lossy"]
    np.testing.assert_allclose(lossy.anchor_tensions / lossy.tensions, 1.02)  # type: ignore[attr-defined]
    sol, move, s, ik = (namespace[k] for k in ("sol", "move", "s", "ik"))
    assert sol.feasible.all()  # type: ignore[attr-defined]
    assert ik.converged  # type: ignore[attr-defined]
    assert s.k_z > 0  # type: ignore[attr-defined]
    assert move.p[-1] == 0.010  # type: ignore[attr-defined]
    fk, sim, cog = (namespace[k] for k in ("fk", "sim", "cog"))
    assert fk.converged[0] and fk.stable[0]  # type: ignore[attr-defined]
    assert np.abs(fk.q[0] - cog.neutral()).max() < 1e-9  # type: ignore[attr-defined]
    assert sim.completed and not sim.slack.any()  # type: ignore[attr-defined]
    assert sim.q[-1, 2] > sim.q[0, 2]  # type: ignore[attr-defined]  (shorter cables lift it)
    ws = namespace["ws"]
    assert ws.feasible.shape == (5,) and ws.feasible[2]  # type: ignore[attr-defined]  (the centre)
    assert (ws.margin[ws.feasible] > 0).all()  # type: ignore[attr-defined]
