"""``cablekit reproduce``: run the studies of the seed documents.

Each study is a module of :mod:`cablekit.reproduce` registered in
:data:`cablekit.reproduce.STUDIES`; ``all`` runs every registered study.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cablekit.errors import CablekitError
from cablekit.reproduce import STUDIES, run_study

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CablekitError(f"cannot create output folder {out}: {exc.strerror}") from None
    names = list(STUDIES) if args.study == "all" else [args.study]
    start = time.perf_counter()
    summaries = []
    for name in names:
        t0 = time.perf_counter()
        summary = run_study(name, out, plots=not args.no_plots)
        summaries.append(f"[{name}] {time.perf_counter() - t0:.1f} s\n{summary}")
    print("\n\n".join(summaries))
    print(f"\nwrote results to {out.resolve()} in {time.perf_counter() - start:.1f} s")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``reproduce`` to the command line."""
    parser = subparsers.add_parser(
        "reproduce",
        help="run the seed documents' studies and write CSV files, plots and summaries",
        description="Reproduce the studies of the seed documents. Studies: "
        + ", ".join(f"{k} ({v.description})" for k, v in STUDIES.items()),
    )
    parser.add_argument("study", choices=[*STUDIES, "all"], help="which study")
    parser.add_argument("--out", required=True, help="output folder (created if missing)")
    parser.add_argument("--no-plots", action="store_true", help="write CSV and summaries only")
    parser.set_defaults(run=_run)
