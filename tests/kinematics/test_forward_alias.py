"""The old home of forward kinematics (``cablekit.kinematics``) still answers, with a warning."""

import subprocess
import sys

import pytest

import cablekit.control
import cablekit.kinematics


def test_the_old_names_warn_and_are_the_new_objects() -> None:
    with pytest.warns(DeprecationWarning, match=r"use cablekit\.control\.forward_kinematics"):
        fk = cablekit.kinematics.forward_kinematics  # type: ignore[attr-defined]
    assert fk is cablekit.control.forward_kinematics
    with pytest.warns(DeprecationWarning, match=r"use cablekit\.control\.ForwardResult"):
        from cablekit.kinematics import ForwardResult  # type: ignore[attr-defined]
    assert ForwardResult is cablekit.control.ForwardResult


def test_the_old_module_warns_and_reads_the_new_package() -> None:
    import cablekit.control.forward as new

    with pytest.warns(DeprecationWarning, match=r"use cablekit\.control\.forward\.WARM_STRIDE"):
        from cablekit.kinematics.forward import WARM_STRIDE  # type: ignore[attr-defined]
    assert WARM_STRIDE == new.WARM_STRIDE
    with pytest.warns(DeprecationWarning, match="removed in 0.2"):
        from cablekit.kinematics.forward import forward_kinematics  # type: ignore[attr-defined]
    assert forward_kinematics is new.forward_kinematics


def test_other_names_are_attribute_errors() -> None:
    import cablekit.kinematics.forward as old

    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = cablekit.kinematics.nope  # type: ignore[attr-defined]
    with pytest.raises(AttributeError, match="no attribute '_Problem'"):
        _ = old._Problem  # type: ignore[attr-defined]


def test_the_kinematics_layer_imports_no_control(tmp_path) -> None:
    code = "import sys, cablekit.kinematics; print(any(m.startswith('cablekit.control') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         check=True, cwd=tmp_path).stdout.strip()  # fmt: skip
    assert out == "False"
