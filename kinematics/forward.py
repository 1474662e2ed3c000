"""Deprecated: forward kinematics moved to :mod:`cablekit.control.forward` (removed in 0.2).

Every public name of the new package reads here with a DeprecationWarning
naming its new place (a PEP 562 module ``__getattr__``; the new module is
resolved by ``importlib``, never imported: the layer contract).
"""

from cablekit.kinematics import moved_to_control

_NEW = "cablekit.control.forward"
_NAMES = (
    "DISTINCT_TOL",
    "FORWARD_TOL",
    "JUMP_FACTOR",
    "MAX_HALVINGS",
    "STABLE_TOL",
    "STALL_TOL",
    "START_ITERATIONS",
    "START_TOL",
    "WARM_NODES",
    "WARM_STRIDE",
    "ForwardResult",
    "ForwardStatus",
    "forward_kinematics",
)


def __getattr__(name: str) -> object:
    """The public name ``name`` of :mod:`cablekit.control.forward`, with a DeprecationWarning."""
    if name in _NAMES:
        return moved_to_control(name, f"{__name__}.{name}", _NEW)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
