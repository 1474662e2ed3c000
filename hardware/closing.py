"""``with thing:`` for the hardware objects: what ends the block closes them."""

from __future__ import annotations

from types import TracebackType
from typing import TypeVar

__all__ = ["Closing"]

_C = TypeVar("_C", bound="Closing")


class Closing:
    """A context manager whose exit calls ``close()`` (idempotent in every subclass).

    Drives, sensors, logs and the rig close on any exit, an exception
    included: a drive gets zero current, a log its last rows.
    """

    def close(self) -> None:
        """Release what the object holds; a second call does nothing."""
        raise NotImplementedError

    def __enter__(self: _C) -> _C:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
