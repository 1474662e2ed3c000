"""One shape for per-sample outcomes of batch results (ground layer).

Every batch result of cablekit (inverse dynamics, forward kinematics,
simulation, IK, workspace, ...) reports, per sample ``k``:

- ``status``: an ``(n,)`` ``int8`` array of codes of the result's own
  :class:`enum.IntEnum` (named ``<Thing>Status``), where code 0 is success
  (``OK``, ``INSIDE``, ``CONVERGED``, ...) and every other code is one
  reason class; ``Status(int(result.status[k]))`` names it.
- ``reason(k)``: ``""`` where sample ``k`` succeeded, else one sentence that
  names the cable, joint or value and the bound it violates.

Results that have long carried ``reason`` as a list keep it indexable:
:class:`Reasons` is that list, and calling it, ``result.reason(k)``, is the
same as ``result.reason[k]``.
"""

from __future__ import annotations


class Reasons(list[str]):
    """Per-sample reasons, ``""`` where a sample succeeded.

    A list (``reasons[k]``, ``len``, iteration) that is also callable, so
    ``result.reason(k)`` reads as it does on every batch result.
    """

    def __call__(self, k: int) -> str:
        """The reason of sample ``k`` (``""`` where it succeeded)."""
        return self[k]


__all__ = ["Reasons"]
