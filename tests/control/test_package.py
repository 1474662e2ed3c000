"""``cablekit.control`` imports its heavy submodules on first use, and its names stay right."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import cablekit.control

#: Submodules (and what they pull in) that a workspace task does not need.
LAZY = ("cablekit.control.arm_control", "cablekit.control.simulation", "scipy.integrate")


def run(code: str, cwd: Path) -> str:
    result = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True, text=True, timeout=60, check=True,
        cwd=cwd,  # not the checkout root (its cablekit/ is the bare source folder)
    )  # fmt: skip
    return result.stdout.strip()


def test_workspace_task_does_not_import_the_controller_or_integrators(tmp_path: Path) -> None:
    code = (
        "import sys, cablekit.control.workspace; "
        f"print(sorted(m for m in {LAZY!r} if m in sys.modules))"
    )
    assert run(code, tmp_path) == "[]"


def test_names_are_the_objects_after_their_submodules_were_imported(tmp_path: Path) -> None:
    # importing a submodule binds its name in the package: stiffness and
    # inverse_dynamics are functions named like their modules
    code = (
        "import types, importlib, cablekit.control as c; "
        "[importlib.import_module('cablekit.control.' + m) for m in "
        "('stiffness', 'inverse_dynamics', 'simulation', 'arm_control', 'statics', "
        "'admittance', 'stiffness_planning', 'tension_distribution')]; "
        "print(sorted(n for n in c.__all__ if isinstance(getattr(c, n), types.ModuleType)))"
    )
    assert run(code, tmp_path) == "[]"


def test_submodules_read_as_attributes_after_a_bare_import(tmp_path: Path) -> None:
    code = (
        "import types, cablekit.control as c; "
        "print(all(isinstance(getattr(c, m), types.ModuleType) for m in "
        "('simulation', 'arm_control', 'statics', 'admittance', 'stiffness_planning', "
        "'workspace', 'interference')))"
    )
    assert run(code, tmp_path) == "True"


@pytest.mark.parametrize("name", cablekit.control.__all__)
def test_every_public_name_is_defined_in_its_module(name: str) -> None:
    value = getattr(cablekit.control, name)
    assert value.__module__.startswith("cablekit.control.")
    assert name in dir(cablekit.control)


def test_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = cablekit.control.nope  # type: ignore[attr-defined]
