"""Subcommands of the ``cablekit`` command line, one module each.

Each module defines ``register(subparsers)``, which adds its parser and sets
``run`` (a function of the parsed arguments returning an exit code) as the
parser's default. :data:`COMMANDS` lists the modules in ``--help`` order.
Nothing here imports Pinocchio: ``cablekit --help`` stays fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from cablekit.robots import CableRobot

COMMANDS = (
    "cablekit.commands.info",
    "cablekit.commands.reproduce",
    "cablekit.commands.view",
    "cablekit.commands.plan",
    "cablekit.commands.hw",
    "cablekit.commands.workspace",
    "cablekit.commands.bench",
    "cablekit.commands.robot",
    "cablekit.commands.caspr",
)


def describe(exc: BaseException) -> str:
    """One line saying what went wrong, for ``cablekit: error: ...``."""
    from cablekit.errors import CablekitError

    if isinstance(exc, CablekitError):
        return str(exc)
    if isinstance(exc, UnicodeDecodeError):
        return f"a file is not UTF-8 text ({exc.reason} at byte {exc.start})"
    if isinstance(exc, OSError):
        where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        reason = exc.strerror or str(exc) or type(exc).__name__
        return f"{where}: {reason}" if where else reason
    return f"internal error, please report it: {type(exc).__name__}: {exc} (-v shows where)"


def load_robot_arg(name: str) -> CableRobot:
    """``load_robot(name)`` for a command-line argument; a file that is not UTF-8 names itself.

    Raises:
        CablekitError: Any failure to load, with ``name`` in the message.
    """
    from cablekit.errors import CablekitError
    from cablekit.robots import load_robot

    try:
        return load_robot(name)
    except UnicodeDecodeError as exc:
        raise CablekitError(
            f"{name}: not UTF-8 text ({exc.reason} at byte {exc.start}); save it as UTF-8"
        ) from None


def finite(value: float, option: str, valid: str, low: float, high: float) -> float:
    """``value`` if ``low < value <= high`` (so finite), else a :class:`CablekitError`.

    Args:
        value: The parsed number.
        option: The option's name (``--duration``), for the message.
        valid: The valid range in words, with its unit (``0 < s <= 3600``).
        low: Exclusive lower bound.
        high: Inclusive upper bound (finite).
    """
    from cablekit.errors import CablekitError

    if not low < value <= high:
        raise CablekitError(f"{option} {value!r} is not valid; valid: {valid}")
    return value
