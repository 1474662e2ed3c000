"""`cablekit view` and the report written by `cablekit reproduce`."""

import html.parser
from pathlib import Path

import numpy as np
import pytest

from cablekit.cli import main
from cablekit.viz.static_html import read_embedded


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_view_arm_writes_a_self_contained_page(tmp_path: Path, capsys) -> None:
    out = tmp_path / "arm.html"
    code, stdout, _ = run(capsys, "view", "arm", "--q", *["0.1"] * 8, "--html", str(out))
    assert code == 0 and str(out.resolve()) in stdout
    page = out.read_text()
    assert "MeshCat.Viewer" in page and 'src="http' not in page  # no external resources
    (scene,) = read_embedded(page)
    assert len(scene.commands) > 100


def test_view_cdpr_animates_a_trajectory_file(tmp_path: Path, capsys) -> None:
    t = np.linspace(0, 20 * np.pi, 7)
    csv = tmp_path / "circle.csv"
    rows = ["t,x,y,z,roll,pitch,yaw,T1"] + [
        f"{ti},{20 + 3 * np.sin(0.1 * ti)},{20 + 3 * np.cos(0.1 * ti)},150,{-np.pi},0,0,1"
        for ti in t
    ]
    csv.write_text("\n".join(rows) + "\n")
    out = tmp_path / "cdpr.html"
    code, _, err = run(capsys, "view", "cdpr", "--trajectory", str(csv), "--html", str(out))
    assert code == 0, err
    assert "set_animation" in str(read_embedded(out.read_text())[0].commands)


def test_unknown_robot_is_a_clear_error(tmp_path: Path, capsys) -> None:
    code, _, err = run(capsys, "view", "scara", "--html", str(tmp_path / "x.html"))
    assert code == 2
    assert "unknown robot 'scara'" in err and "cdpr, cogiro, arm" in err


def test_trajectory_with_missing_columns_is_a_clear_error(tmp_path: Path, capsys) -> None:
    csv = tmp_path / "bad.csv"
    csv.write_text("t,x,y,z\n0,1,2,3\n")
    code, _, err = run(capsys, "view", "cdpr", "--trajectory", str(csv), "--html", "x.html")
    assert code == 2
    assert "missing columns yaw, pitch, roll for cdpr6" in err and str(csv) in err
    arm_csv = tmp_path / "arm.csv"
    arm_csv.write_text("N,q1,q2\n1,0,0\n")
    code, _, err = run(capsys, "view", "arm", "--trajectory", str(arm_csv), "--html", "x.html")
    assert code == 2 and "missing columns q3, q4, q5, q6, q7, q8 for arm8" in err
    arm_csv.write_text("q1,q2,q3,q4,q5,q6,q7,q8\n0,0,0,0,zero,0,0,0\n")
    code, _, err = run(capsys, "view", "arm", "--trajectory", str(arm_csv), "--html", "x.html")
    assert code == 2 and f"{arm_csv}:2: column 'q5': 'zero' is not a number" in err


def test_unwritable_output_is_a_clear_error(tmp_path: Path, capsys) -> None:
    code, _, err = run(capsys, "view", "cogiro", "--html", str(tmp_path / "no" / "x.html"))
    assert code == 2 and "does not exist; create it first" in err
    code, _, err = run(capsys, "view", "cogiro", "--html", str(tmp_path))
    assert code == 2 and "names a folder" in err
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = run(capsys, "view", "arm", "--q", *["0"] * 7, "--html", "x.html")
    assert code == 2 and "--q has 7 values; arm8 needs nq = 8" in err
    code, _, err = run(capsys, "reproduce", "robots", "--out", str(blocker / "out"))
    assert code == 2 and "cannot create output folder" in err


class _Links(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for key, value in attrs:
            if key in ("href", "src") and value:
                self.links.append(value)


def local_links(page: str) -> list[str]:
    parser = _Links()
    parser.feed(page)
    return [
        link
        for link in parser.links
        if not link.startswith(("data:", "#", "http:", "https:", "mailto:"))
    ]


def test_reproduce_writes_a_report_with_no_broken_links(tmp_path: Path, capsys) -> None:
    code, stdout, err = run(capsys, "reproduce", "scenes", "--out", str(tmp_path))
    assert code == 0, err
    report = tmp_path / "report.html"
    assert f"report: {report.resolve()}" in stdout
    page = report.read_text()
    links = local_links(page)
    assert "scene_cdpr6.html" in links and "summary_scenes.txt" in links
    assert all((tmp_path / link).is_file() for link in links), links
    scenes = sorted(p.name for p in tmp_path.glob("scene_*.html"))
    assert len(read_embedded(page)) == len(scenes) >= 6


def test_serve_keeps_a_live_server_until_interrupted(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import urllib.error
    import urllib.request

    out = tmp_path / "live.html"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cablekit", "view", "arm", "--html", str(out), "--serve"],
        cwd=tmp_path,  # not the checkout root (its cablekit/ is the bare source folder)
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = ""
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.startswith("live scene at "):
                url = line.split()[3]
                break
        assert url.startswith("http://127.0.0.1:"), url
        with urllib.request.urlopen(url, timeout=10) as response:
            assert b"MeshCat" in response.read()
        assert out.is_file()
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    with pytest.raises(urllib.error.URLError):
        urllib.request.urlopen(url, timeout=5)
