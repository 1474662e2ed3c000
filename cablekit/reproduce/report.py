"""``report.html``: one page with every study's summary, plot, data file and scene.

The page is self-contained: plots are embedded as PNG data, scenes as
inline meshcat viewers (one copy of meshcat's viewer script for all of
them), summaries as text. It also links every file of the output folder by
a relative path (CSV data, the PNG files, the standalone scene pages), so
nothing is broken when the folder travels with it.
"""

from __future__ import annotations

import base64
import csv
import dataclasses
import datetime
import html
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from cablekit.errors import CablekitError, ViewerError
from cablekit.io import write_text
from cablekit.viz.static_html import EmbeddedScene, read_embedded, scene_page

__all__ = ["REPORT_NAME", "StudyResult", "write_report"]

#: File name of the report inside the output folder.
REPORT_NAME = "report.html"

_STYLE = """
body { margin: 0 auto; max-width: 1200px; padding: 0 16px 40px; color: #222; }
h1 { margin-top: 24px; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: 4px; margin-top: 36px; }
pre { background: #f5f6f8; padding: 10px; overflow-x: auto; font-size: 13px; }
img.plot { max-width: 100%; border: 1px solid #ddd; margin: 6px 0; }
figure { margin: 12px 0; }
figcaption { font-size: 13px; color: #555; }
table { border-collapse: collapse; font-size: 13px; }
td, th { border: 1px solid #ddd; padding: 3px 8px; text-align: left; }
.ck-scene { border: 1px solid #ccc; margin: 8px 0; }
"""


class StudyResult(NamedTuple):
    """One study's run, for the report.

    Attributes:
        name: CLI name of the study.
        description: What it reproduces.
        summary: Its one-screen summary.
        seconds: Run time [s].
        files: Files (relative to the output folder) it wrote or updated.
        summary_file: Relative path of the summary's text file.
    """

    name: str
    description: str
    summary: str
    seconds: float
    files: tuple[str, ...]
    summary_file: str


def _link(rel: str, text: str | None = None) -> str:
    return f'<a href="{html.escape(rel)}">{html.escape(text or rel)}</a>'


def _csv_note(path: Path) -> str:
    try:
        with path.open(newline="") as handle:
            reader = csv.reader(handle)
            header = next(reader, [])
            rows = sum(1 for _ in reader)
    except (OSError, UnicodeDecodeError):
        return ""
    cols = ", ".join(header[:12]) + (", ..." if len(header) > 12 else "")
    return f"{rows} rows; columns {html.escape(cols)}"


def _figure(out: Path, rel: str) -> str:
    data = base64.b64encode((out / rel).read_bytes()).decode("ascii")
    return (
        f'<figure><img class="plot" alt="{html.escape(rel)}" '
        f'src="data:image/png;base64,{data}"><figcaption>{_link(rel)}</figcaption></figure>'
    )


def _files_table(out: Path, files: Sequence[str]) -> str:
    rows = []
    for rel in files:
        path = out / rel
        note = _csv_note(path) if path.suffix == ".csv" else ""
        size = f"{path.stat().st_size / 1024:.0f} kB"
        rows.append(f"<tr><td>{_link(rel)}</td><td>{size}</td><td>{note}</td></tr>")
    if not rows:
        return ""
    return (
        "<table><tr><th>file</th><th>size</th><th>contents</th></tr>" + "".join(rows) + "</table>"
    )


def write_report(out: Path, results: Sequence[StudyResult], seconds: float) -> Path:
    """Write ``out/report.html`` from the studies' results and the folder's files.

    Every PNG in ``out`` is embedded (under the study that wrote it, or under
    "Other files"), every ``scene_*.html`` page is embedded as a live scene,
    and every file is linked.

    Raises:
        ViewerError: The report cannot be written.
    """
    out = Path(out)
    report = out / REPORT_NAME
    all_files = sorted(
        str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and p != report
    )
    claimed: set[str] = set()
    body = [
        "<h1>cablekit reproductions</h1>",
        f"<p>{len(results)} studies in {seconds:.1f} s, "
        f"{datetime.datetime.now().isoformat(timespec='seconds')}. Output folder: "
        f"{html.escape(str(out.resolve()))}.</p>",
        "<ul>"
        + "".join(
            f'<li><a href="#study-{r.name}">{html.escape(r.name)}</a>: '
            f"{html.escape(r.description)}</li>"
            for r in results
        )
        + '<li><a href="#scenes">scenes</a></li><li><a href="#files">all files</a></li></ul>',
    ]
    for r in results:
        files = [f for f in r.files if f in all_files]
        claimed.update(files)
        claimed.add(r.summary_file)
        body.append(
            f'<h2 id="study-{r.name}">{html.escape(r.name)}: {html.escape(r.description)}</h2>'
        )
        body.append(
            f"<p>run time {r.seconds:.1f} s; summary file {_link(r.summary_file)}</p>"
            f"<pre>{html.escape(r.summary)}</pre>"
        )
        body.extend(_figure(out, f) for f in files if f.endswith(".png"))
        body.append(_files_table(out, [f for f in files if not f.endswith(".png")]))
    scenes: list[str | EmbeddedScene] = ['<h2 id="scenes">Scenes</h2>']
    scene_files = [
        f for f in all_files if Path(f).name.startswith("scene_") and f.endswith(".html")
    ]
    if not scene_files:
        scenes.append("<p>No scenes were written (run with plots on).</p>")
    for k, rel in enumerate(scene_files):
        try:
            embedded = read_embedded((out / rel).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError):
            embedded = []
        for j, scene in enumerate(embedded):
            scenes.append(
                f"<h3>{html.escape(scene.title)}</h3><p>standalone page: {_link(rel)}</p>"
            )
            scenes.append(dataclasses.replace(scene, key=f"s{k}_{j}"))
    other = [f for f in all_files if f not in claimed and f not in scene_files]
    tail = ['<h2 id="files">Other files</h2>']
    tail.extend(_figure(out, f) for f in other if f.endswith(".png"))
    tail.append(_files_table(out, all_files))
    page = scene_page(
        "cablekit report",
        [*body, *scenes, *tail],
        extra_style=_STYLE,
        scene_height="520px",
    )
    try:
        write_text(report, page)
    except CablekitError as exc:
        raise ViewerError(f"cannot write the report: {exc}", report) from None
    return report
