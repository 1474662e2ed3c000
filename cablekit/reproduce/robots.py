"""Study ``robots``: a summary of every bundled robot, written to ``robots.txt``."""

from __future__ import annotations

from pathlib import Path

from cablekit.commands.info import robot_summary
from cablekit.io import write_text
from cablekit.robots import BUNDLED_ROBOTS, load_robot

DESCRIPTION = "summaries of the bundled robots"


def run(out: Path, plots: bool = True) -> str:
    """Write ``out/robots.txt`` and return its text."""
    text = "\n".join(robot_summary(load_robot(name)) for name in BUNDLED_ROBOTS)
    write_text(out / "robots.txt", text + "\n")
    return text
