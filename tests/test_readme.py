"""The README's Python snippets run, in order, in one namespace."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_snippets_run() -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)
    sol, move, s, ik = (namespace[k] for k in ("sol", "move", "s", "ik"))
    assert sol.feasible.all()  # type: ignore[attr-defined]
    assert ik.converged  # type: ignore[attr-defined]
    assert s.k_z > 0  # type: ignore[attr-defined]
    assert move.p[-1] == 0.010  # type: ignore[attr-defined]
