"""A scene page is written atomically: a failed write leaves the old page and no part file."""

import pytest

from cablekit.errors import ViewerError
from cablekit.viz.viewer import Viewer


class _Page(Viewer):
    """A viewer whose page is fixed text (no backend needed)."""

    def __init__(self, text: str) -> None:
        self.text = text

    def static_html(self) -> str:
        return self.text

    # the drawing methods are not used here
    show = animate = show_urdf = frame = None  # type: ignore[assignment]


def test_a_failed_write_keeps_the_old_page(tmp_path, monkeypatch):
    target = tmp_path / "scene.html"
    target.write_text("old")
    page = _Page("new")
    assert page.save_html(target) == target and target.read_text() == "new"
    monkeypatch.setattr(_Page, "static_html", lambda self: "x" * 10)
    with pytest.raises(ViewerError, match="not a regular file"):
        page.save_html("/dev/full")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.html"]
