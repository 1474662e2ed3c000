"""Per-thread Pinocchio data: the scratch a robot's calls compute in.

A routine that takes the scratch fills what it reads before reading it, so
nothing one call leaves behind changes a later result. Each thread gets its
own data (threads never share one), and a pickled robot carries none: the
process that unpickles it builds its own on first use.
"""

from __future__ import annotations

import threading

import pinocchio as pin

__all__ = ["ThreadScratch"]


class ThreadScratch:
    """One Pinocchio ``Data`` of ``model`` per thread, created on first use."""

    def __init__(self, model: pin.Model) -> None:
        """Scratch for ``model`` (kept by reference: the robot's own copy)."""
        self._model = model
        self._local = threading.local()

    def data(self) -> pin.Data:
        """This thread's data."""
        data = getattr(self._local, "data", None)
        if data is None:
            data = self._local.data = self._model.createData()
        return data

    def __getstate__(self) -> dict[str, object]:
        """Pickle the model only (a Dask worker builds its own data)."""
        return {"_model": self._model}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state, _local=threading.local())
