"""The output comparator that checks a restructuring changed no number."""

import json

from compare_outputs import close, compare_folders, main


def _write(folder, name, text):
    folder.mkdir(exist_ok=True)
    (folder / name).write_text(text)


def test_close_is_relative_and_nan_aware():
    assert close(1.0, 1.0 + 5e-13, 1e-12)
    assert not close(1.0, 1.0 + 5e-12, 1e-12)
    assert close(0.0, 0.0, 1e-12) and not close(0.0, 1e-300, 1e-12)
    assert close(float("nan"), float("nan"), 1e-12) and not close(float("nan"), 1.0, 1e-12)
    assert close(float("inf"), float("inf"), 1e-12) and not close(float("inf"), 1e308, 1e-12)


def test_folders_report_each_changed_cell(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    _write(old, "a.csv", "t,x\n0,1.0\n1,2.0\n")
    _write(new, "a.csv", "t,x\n0,1.0\n1,2.0000000001\n")
    _write(old, "s.json", json.dumps({"k": [1.0, 2.0], "name": "cdpr6"}))
    _write(new, "s.json", json.dumps({"k": [1.0, 2.0], "name": "cdpr6"}))
    _write(old, "summary_x.txt", "margin 1.5 N at pose 3\n")
    _write(new, "summary_x.txt", "margin 1.6 N at pose 3\n")
    _write(old, "gone.csv", "a\n1\n")
    compared, diffs = compare_folders(old, new)
    assert compared == ["a.csv", "s.json", "summary_x.txt"]
    assert diffs == [
        "a.csv: row 2, column x: 2.0 -> 2.0000000001",
        f"gone.csv: missing in {new}",
        "summary_x.txt: line 1: 'margin 1.5 N at pose 3' -> 'margin 1.6 N at pose 3'",
    ]


def test_equal_folders_exit_zero(tmp_path, capsys):
    old, new = tmp_path / "old", tmp_path / "new"
    for folder in (old, new):
        _write(folder, "a.csv", "t,x\n0,nan\n1,-0\n")
    assert main([str(old), str(new)]) == 0
    assert "1 files compared, 0 differences" in capsys.readouterr().out
    _write(new, "a.csv", "t,x\n0,nan\n1,1e-300\n")
    assert main([str(old), str(new)]) == 1
