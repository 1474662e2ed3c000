"""``cablekit reproduce``: run the studies of the seed documents.

Each study is a module of :mod:`cablekit.reproduce` registered in
:data:`cablekit.reproduce.STUDIES`; ``all`` runs every registered study.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from cablekit.errors import CablekitError
from cablekit.reproduce import STUDIES, run_study

__all__ = ["register"]


#: Studies that use the others' output files and so run last in ``all``.
_RUN_LAST = ("scenes",)


def _snapshot(out: Path) -> dict[str, float]:
    return {str(p.relative_to(out)): p.stat().st_mtime for p in out.rglob("*") if p.is_file()}


def _run(args: argparse.Namespace) -> int:
    from cablekit.commands import describe
    from cablekit.io import write_text
    from cablekit.reproduce.report import StudyResult, write_report

    if not args.out.strip():
        raise CablekitError("--out is empty; give the output folder, e.g. --out results")
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CablekitError(f"cannot create output folder {out}: {exc.strerror}") from None
    if args.study == "all":
        names = [n for n in STUDIES if n not in _RUN_LAST] + [n for n in _RUN_LAST if n in STUDIES]
    else:
        names = [args.study]
    start = time.perf_counter()
    summaries = []
    results = []
    failed: list[str] = []
    for number, name in enumerate(names, start=1):
        print(
            f"[{number}/{len(names)}] {name}: {STUDIES[name].description} ...",
            file=sys.stderr,
            flush=True,
        )
        t0 = time.perf_counter()
        before = _snapshot(out)
        try:
            summary = run_study(name, out, plots=not args.no_plots)
        except (CablekitError, OSError) as exc:
            failed.append(name)
            summary = f"FAILED: {describe(exc)}"
        seconds = time.perf_counter() - t0
        summary_file = f"summary_{name}.txt"
        write_text(out / summary_file, summary + "\n")
        after = _snapshot(out)
        files = tuple(f for f, m in after.items() if before.get(f) != m and f != summary_file)
        results.append(
            StudyResult(name, STUDIES[name].description, summary, seconds, files, summary_file)
        )
        summaries.append(f"[{name}] {seconds:.1f} s\n{summary}")
    report = write_report(out, results, time.perf_counter() - start)
    print("\n\n".join(summaries))
    print(f"\nwrote results to {out.resolve()} in {time.perf_counter() - start:.1f} s")
    print(f"report: {report.resolve()}")
    if failed:
        raise CablekitError(f"studies failed: {', '.join(failed)} (see their summaries above)")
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
