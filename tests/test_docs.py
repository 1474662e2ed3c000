"""The tutorials of the documentation site run: each one's Python blocks, in order, in one namespace."""

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
TUTORIALS = sorted((DOCS / "tutorials").glob("*.md"))


def test_there_are_four_tutorials() -> None:
    assert [p.name[:2] for p in TUTORIALS] == ["01", "02", "03", "04"]


@pytest.mark.parametrize("page", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_tutorial_runs(page: Path) -> None:
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
    assert blocks, f"{page.name} has no Python block"
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(compile(block, str(page), "exec"), namespace)


def test_the_site_builds_without_a_warning(tmp_path: Path) -> None:
    """``make docs``: mkdocs --strict turns every warning (a broken link or reference) into a failure."""
    import subprocess
    import sys

    mkdocs = Path(sys.executable).with_name("mkdocs")
    done = subprocess.run(
        [str(mkdocs), "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=DOCS.parent, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "site" / "reference" / "control" / "index.html").is_file()


GUIDE = DOCS / "guide.md"


def test_the_guided_tour_runs() -> None:
    """docs/guide.md: its Python blocks, in order, in one namespace, give what its comments say."""
    import numpy as np

    from cablekit.kinematics.cables import CABLE_MODELS

    blocks = re.findall(r"```python\n(.*?)```", GUIDE.read_text(), flags=re.S)
    assert blocks
    models = dict(CABLE_MODELS)
    namespace: dict[str, object] = {}
    try:
        for block in blocks:
            exec(compile(block, str(GUIDE), "exec"), namespace)
    finally:  # the guide registers a model of its own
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


ARCHITECTURE = DOCS / "architecture.md"


def _library_modules() -> list[str]:
    """Every module and subpackage one level below each layer's package (private ones aside)."""
    import pkgutil

    import cablekit

    layers = ["cablekit", "cablekit.robots", "cablekit.kinematics", "cablekit.control"]
    layers += ["cablekit.hardware", "cablekit.commands", "cablekit.reproduce", "cablekit.viz"]
    names = []
    for layer in layers:
        package = __import__(layer, fromlist=["__path__"]) if layer != "cablekit" else cablekit
        for info in pkgutil.iter_modules(package.__path__):
            if not info.name.startswith("_") and f"{layer}.{info.name}" not in layers:
                names.append(f"{layer}.{info.name}")
    return names


def test_the_architecture_page_names_every_module() -> None:
    text = ARCHITECTURE.read_text()
    missing = [name for name in _library_modules() if f"`{name}`" not in text]
    assert not missing, f"docs/architecture.md does not name {missing}"


def test_the_architecture_page_runs() -> None:
    blocks = re.findall(r"```python\n(.*?)```", ARCHITECTURE.read_text(), flags=re.S)
    assert blocks
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(compile(block, str(ARCHITECTURE), "exec"), namespace)
