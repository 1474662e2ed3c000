"""Self-contained meshcat HTML without a server.

:class:`SceneRecorder` stands in for meshcat's ``ViewerWindow``: a
``meshcat.Visualizer(window=SceneRecorder())`` sends its commands here, and
the recorder keeps the scene tree exactly as meshcat's zmq server does (per
node: the last object, transform, properties and animation; ``delete``
drops a subtree). :func:`scene_page` turns recorded scenes into one HTML
file that inlines meshcat's ``main.min.js`` and replays the commands
synchronously, so the file works offline, from disk, in any WebGL browser.
"""

from __future__ import annotations

import base64
import html
import importlib.resources
import json
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import umsgpack

__all__ = [
    "EmbeddedScene",
    "SceneRecorder",
    "meshcat_javascript",
    "read_embedded",
    "scene_page",
    "viewer_block",
]


@dataclass
class _Node:
    object: bytes | None = None
    transform: bytes | None = None
    properties: dict[str, bytes] = field(default_factory=dict)
    animation: bytes | None = None
    children: dict[str, _Node] = field(default_factory=dict)

    def find(self, path: Sequence[str]) -> _Node:
        node = self
        for name in path:
            node = node.children.setdefault(name, _Node())
        return node

    def walk(self) -> Iterator[_Node]:
        yield self
        for child in self.children.values():
            yield from child.walk()


class SceneRecorder:
    """A meshcat window that records the scene instead of serving it."""

    def __init__(self) -> None:
        self.tree = _Node()

    def send(self, command: Any) -> None:
        """Record one meshcat command (anything with a ``lower()`` method)."""
        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in str(data.get("path", "")).split("/") if p]
        if kind == "set_animation":
            self.tree.animation = packed
            return
        if kind == "delete":
            if not path:
                self.tree = _Node()
                return
            self.tree.find(path[:-1]).children.pop(path[-1], None)
            return
        node = self.tree.find(path)
        if kind == "set_object":
            node.object = packed
            node.properties = {}
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties[str(data["property"])] = packed

    def commands(self) -> list[bytes]:
        """The msgpack commands that rebuild the scene, in meshcat's server order."""
        out: list[bytes] = []
        for node in self.tree.walk():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties.values())
            if node.transform is not None:
                out.append(node.transform)
        if self.tree.animation is not None:
            out.append(self.tree.animation)
        return out


@lru_cache(maxsize=1)
def meshcat_javascript() -> str:
    """Meshcat's viewer bundle (``main.min.js``), shipped with the meshcat package."""
    path = importlib.resources.files("meshcat") / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


_DECODE_JS = """
function cablekitShowScene(div, commands) {
  const viewer = new MeshCat.Viewer(div);
  const resize = viewer.set_3d_pane_size.bind(viewer);
  // meshcat sizes its pane to the window height; size it to its own box.
  viewer.set_3d_pane_size = (w, h) =>
    resize(w === undefined ? div.offsetWidth : w, h === undefined ? div.offsetHeight : h);
  viewer.set_3d_pane_size();
  for (const text of commands) {
    const raw = atob(text);
    const bytes = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }
  return viewer;
}
"""


@dataclass(frozen=True)
class EmbeddedScene:
    """A recorded scene ready to be placed in a page.

    Attributes:
        key: Identifier used for the scene's element ids (letters, digits, ``_``).
        title: Caption.
        commands: The recorded msgpack commands.
        legend_html: HTML shown over the scene (colour scale, notes); may be empty.
    """

    key: str
    title: str
    commands: tuple[bytes, ...]
    legend_html: str = ""


def _json_for_script(value: object) -> str:
    """JSON that is safe inside a ``<script>`` element."""
    return json.dumps(value).replace("</", "<\\/")


def viewer_block(scene: EmbeddedScene, height: str = "480px") -> str:
    """HTML for one scene: a sized pane, its overlay, its data and the script that fills it.

    The page must already contain :func:`meshcat_javascript` and the decoder
    (see :func:`scene_page`). The scene's data sit in a JSON script element
    (``id="data_<key>"``), which :func:`read_embedded` reads back.
    """
    data = {
        "key": scene.key,
        "title": scene.title,
        "legend_html": scene.legend_html,
        "commands": [base64.b64encode(c).decode("ascii") for c in scene.commands],
    }
    overlay = f'<div class="ck-overlay">{scene.legend_html}</div>' if scene.legend_html else ""
    return f"""<div class="ck-scene" style="height: {height}">
<div class="ck-pane" id="scene_{scene.key}"></div>{overlay}
</div>
<script type="application/json" id="data_{scene.key}" class="cablekit-scene">
{_json_for_script(data)}
</script>
<script>
cablekitShowScene(document.getElementById("scene_{scene.key}"),
  JSON.parse(document.getElementById("data_{scene.key}").textContent).commands);
</script>"""


_DATA_RE = re.compile(
    r'<script type="application/json" id="data_[A-Za-z0-9_]+" class="cablekit-scene">'
    r"\n(.*?)\n</script>",
    re.S,
)


def read_embedded(page: str) -> list[EmbeddedScene]:
    """The scenes of a page written by :func:`scene_page`, in page order."""
    out = []
    for match in _DATA_RE.finditer(page):
        data = json.loads(match.group(1))
        commands = tuple(base64.b64decode(c) for c in data["commands"])
        out.append(EmbeddedScene(data["key"], data["title"], commands, data["legend_html"]))
    return out


_STYLE = """
body { margin: 0; font-family: sans-serif; }
.ck-scene { position: relative; width: 100%; overflow: hidden; }
.ck-pane { width: 100%; height: 100%; background: linear-gradient(#f4f6fa, #9eabbd); }
.ck-overlay { position: absolute; left: 8px; bottom: 8px; padding: 6px 8px;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; font-size: 13px; max-width: 60%; }
.ck-bar { width: 220px; height: 12px; margin: 3px 0; }
.ck-ends { display: flex; justify-content: space-between; width: 220px; }
"""


def scene_page(
    title: str,
    body: Sequence[str | EmbeddedScene],
    *,
    extra_style: str = "",
    scene_height: str = "100vh",
) -> str:
    """A complete self-contained HTML page.

    Args:
        title: Page title.
        body: HTML fragments and scenes, in page order.
        extra_style: CSS appended to the page's style sheet.
        scene_height: CSS height of each scene pane.
    """
    parts = []
    for item in body:
        parts.append(viewer_block(item, scene_height) if isinstance(item, EmbeddedScene) else item)
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{html.escape(title)}</title>
<style>{_STYLE}{extra_style}</style>
<script>
{meshcat_javascript()}
</script>
<script>{_DECODE_JS}</script>
</head>
<body>
{chr(10).join(parts)}
</body>
</html>
"""
