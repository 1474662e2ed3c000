"""Reproductions of the source documents' studies.

The sources: Yan & Shang, "Catenary model and dynamic analysis of a 6-DOF
cable-driven parallel robot" (J. USTC 45(7), 2015), for cdpr6; and the design
manual of a variable-stiffness hyper-redundant cable-driven arm, for arm8.

A study is a module here with a ``run(out: Path, plots: bool) -> str``
function (it writes its files into ``out`` and returns a one-screen summary)
and a ``DESCRIPTION`` string; register it in :data:`STUDIES`.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import NamedTuple

from cablekit.errors import CablekitError

__all__ = ["STUDIES", "Study", "run_study"]


class Study(NamedTuple):
    """A registered study: the module that runs it and what it reproduces."""

    module: str
    description: str


#: Studies by CLI name, in the order ``reproduce all`` runs them.
STUDIES: dict[str, Study] = {
    "robots": Study("cablekit.reproduce.robots", "summaries of the bundled robots"),
    "cdpr": Study(
        "cablekit.reproduce.cdpr", "Yan & Shang 2015: cdpr6 straight vs catenary ID (+ cogiro8)"
    ),
    "arm": Study(
        "cablekit.reproduce.arm", "arm design manual: arm8 placo IK, stiffness map, weight test"
    ),
    "tension": Study(
        "cablekit.reproduce.tension", "arm design manual: tension hold/steps, emulated C610"
    ),
    "twin": Study(
        "cablekit.reproduce.twin", "arm design manual: the closed-loop twin, 4 experiments"
    ),
    "forward": Study(
        "cablekit.reproduce.forward", "pose from cable lengths (FK) and open-loop simulation"
    ),
    "workspace": Study(
        "cablekit.reproduce.workspace",
        "wrench-feasible workspace, straight vs catenary (cogiro8, cdpr6)",
    ),
    "scenes": Study("cablekit.reproduce.scenes", "meshcat scenes of every robot (static HTML)"),
}


def run_study(name: str, out: Path, plots: bool = True) -> str:
    """Run the study called ``name``, writing into ``out``; return its summary."""
    if name not in STUDIES:
        raise CablekitError(f"unknown study {name!r}; valid: {', '.join(STUDIES)}")
    module = importlib.import_module(STUDIES[name].module)
    return str(module.run(Path(out), plots))
