"""Deprecated: the worker plugin is :class:`cablekit.control.batch.teardown.FreezeAtTeardown`."""

from __future__ import annotations

import warnings
from typing import Any

__all__: list[str] = []


def __getattr__(name: str) -> Any:
    """``FreezeAtTeardown``, with a ``DeprecationWarning`` naming its new home."""
    if name != "FreezeAtTeardown":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from cablekit.control.batch.teardown import FreezeAtTeardown

    warnings.warn(
        "cablekit.commands.worker_exit.FreezeAtTeardown is deprecated; use "
        "cablekit.control.batch.teardown.FreezeAtTeardown",
        DeprecationWarning,
        stacklevel=2,
    )
    return FreezeAtTeardown
