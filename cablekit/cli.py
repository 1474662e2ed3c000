"""The ``cablekit`` command line; subcommands live in :mod:`cablekit.commands`.

Exit codes: 0 success; 1 a failed run: a check or a limit failed (``hw
selftest``, ``plan arm``), the hardware or a numerical solver failed, or an
internal error; 2 a usage error: bad options or input, a file that cannot be
read or written (one line ``cablekit: error: ...`` on stderr, argparse's
usage errors too; the error's ``exit_code`` says which); 130
interrupted (Ctrl-C, one line ``cablekit: interrupted``); 141 (128 + SIGPIPE,
as a shell reports a command killed by the signal) when the reader of stdout
went away (``cablekit hw monitor | head -1``), silently. ``-v``/``--verbose``
prints the traceback above the error line and logs info (``-vv``: debug);
``-q``/``--quiet`` logs errors only; the records of the standard
:mod:`logging` module under ``cablekit`` (hardware faults) go to stderr.
``--version`` prints the version.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import logging
import os
import sys
import traceback
from collections.abc import Sequence
from typing import TextIO

from cablekit.commands import COMMANDS, describe

__all__ = [
    "EXIT_ERROR",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_PIPE",
    "build_parser",
    "configure_logging",
    "console",
    "main",
]

EXIT_FAILED = 1  #: a run that started and failed (hardware, solver, internal error)
EXIT_ERROR = 2  #: bad input, unreadable or unwritable file
EXIT_INTERRUPTED = 130  #: Ctrl-C (128 + SIGINT)
EXIT_PIPE = 141  #: stdout closed by its reader (128 + SIGPIPE)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="cablekit",
        description="Model, analyse and drive cable-driven robots on Pinocchio.",
        epilog="exit codes: 0 ok, 1 a failed run (a check, the hardware, a solver), "
        "2 a usage error (options, input, files), 130 interrupted, 141 stdout closed",
    )
    parser.add_argument(
        "--version", action="version", version=f"cablekit {_version()}", help="print the version"
    )
    noise = parser.add_mutually_exclusive_group()
    noise.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="log more (-v: info and the traceback of an error, -vv: debug)",
    )
    noise.add_argument("-q", "--quiet", action="store_true", help="log errors only (no warnings)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def _version() -> str:
    from cablekit import __version__

    return __version__


class _Stderr(logging.StreamHandler):
    """A stream handler writing to whatever ``sys.stderr`` is when a record comes."""

    @property
    def stream(self) -> TextIO:
        return sys.stderr

    @stream.setter
    def stream(self, value: object) -> None:
        pass


def configure_logging(verbose: int, quiet: bool) -> None:
    """Send the ``logging`` records of cablekit (hardware faults, progress) to stderr.

    Warnings by default, errors only with ``quiet``, info with one ``-v``,
    debug with two. One handler on the ``cablekit`` logger (the root logger
    is left alone), replaced on a second call.
    """
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO)[min(verbose, 1)]
    if verbose >= 2:
        level = logging.DEBUG
    logger = logging.getLogger("cablekit")
    for old in [h for h in logger.handlers if isinstance(h, _Stderr)]:
        logger.removeHandler(old)
    handler = _Stderr()
    handler.setFormatter(logging.Formatter("cablekit: %(levelname)s: %(name)s: %(message)s"))
    logger.addHandler(handler)
    logger.setLevel(level)


def exit_code(exc: BaseException) -> int:
    """2 for bad input (cablekit's input errors, file errors), 1 for a failed run."""
    from cablekit.errors import CablekitError

    if isinstance(exc, CablekitError):
        return int(exc.exit_code)
    if isinstance(exc, (OSError, UnicodeDecodeError)):
        return EXIT_ERROR  # a path that cannot be read or written
    return EXIT_FAILED  # an internal error


def _check_numbers(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse a number option whose value argparse did not convert (``--x=--`` gives [])."""
    actions = list(parser._actions)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                actions += sub._actions
                for nested in sub._actions:
                    if isinstance(nested, argparse._SubParsersAction):
                        for leaf in nested.choices.values():
                            actions += leaf._actions
    for action in actions:
        if action.type in (float, int) and action.nargs is None:
            value = getattr(args, action.dest, None)
            if isinstance(value, list):
                option = "/".join(action.option_strings) or action.dest
                parser.error(f"{option} needs a number, got '--'")


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout replaced (tests) or already gone
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cablekit`` console script; returns the exit code (module docstring).

    Every exception of a run becomes one ``cablekit: error: ...`` line and
    exit code 2 (with ``-v`` the traceback first); argparse's usage errors
    exit 2 through ``SystemExit`` as usual.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    _check_numbers(parser, args)
    configure_logging(args.verbose, args.quiet)
    try:
        return int(args.run(args))
    except KeyboardInterrupt:
        if args.verbose:
            traceback.print_exc()
        print("cablekit: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_PIPE
    except Exception as exc:  # the one place that turns any failure into an exit code
        if args.verbose:
            traceback.print_exc()
        print(f"cablekit: error: {describe(exc)}", file=sys.stderr)
        return exit_code(exc)


def console() -> int:
    """The ``cablekit`` console script: :func:`main`, then a quick exit of the interpreter.

    After the command every object of the process is frozen out of the
    garbage collector's reach (``gc.freeze``), so the interpreter's exit skips
    the collections that walk the imports: 0.17 s of CPU for a process that
    imported zarr, Dask, matplotlib and Pinocchio, 0.02 s frozen. ``--help``
    and usage errors (``SystemExit``) too. A caller of :func:`main` keeps its
    collector as it was.
    """
    try:
        return main()
    finally:
        gc.freeze()


if __name__ == "__main__":
    raise SystemExit(console())
