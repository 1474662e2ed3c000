"""cablekit.io: one way to write files, tables that read back bit-identical."""

import pathlib
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import cablekit
from cablekit.errors import CablekitError
from cablekit.io import read_table, write_rows, write_table

floats = st.floats(allow_nan=False, allow_infinity=False, width=64)


@given(st.lists(st.lists(floats, min_size=3, max_size=3), min_size=0, max_size=20))
def test_tables_round_trip_float64_exactly(tmp_path_factory, rows):
    path = tmp_path_factory.mktemp("io") / "t.csv"
    data = np.array(rows, dtype=float).reshape(len(rows), 3)
    write_table(path, ["a", "b", "c"], data)
    back = read_table(path)
    assert back.columns == ("a", "b", "c")
    assert back.data.shape == data.shape
    assert np.array_equal(back.data.view(np.int64), data.view(np.int64))  # bit for bit
    if len(rows):
        assert np.array_equal(back.column("b"), data[:, 1])


def test_bad_tables_are_refused_with_file_and_line(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("a,b\n1,2\n3\n")
    with pytest.raises(CablekitError, match=r"bad.csv, line 3: 1 fields; valid: 2"):
        read_table(path)
    path.write_text("a,b\n1,x\n")
    with pytest.raises(CablekitError, match="line 2: a field is not a number"):
        read_table(path)
    with pytest.raises(CablekitError, match="3 columns named, data of shape"):
        write_table(tmp_path / "w.csv", ["a", "b", "c"], np.zeros((2, 2)))
    with pytest.raises(CablekitError, match="no column 'z'; valid: a, b"):
        read_table(_good(tmp_path)).column("z")


def _good(tmp_path):
    return write_table(tmp_path / "good.csv", ["a", "b"], np.ones((1, 2)))


def test_mixed_rows_keep_names_flags_and_full_precision(tmp_path):
    x = 0.1 + 0.2
    path = write_rows(tmp_path / "m.csv", ["case", "value", "n", "ok", "note"], [
        ["a, quoted", x, 3, True, None],
    ])  # fmt: skip
    text = path.read_text().splitlines()
    assert text[0] == "case,value,n,ok,note"
    assert text[1] == f'"a, quoted",{x!r},3,True,'
    assert float(text[1].split(",")[2]) == x


def test_no_library_module_uses_pyplot_or_sets_the_backend():
    root = pathlib.Path(cablekit.__file__).resolve().parent
    here = pathlib.Path(__file__).resolve().parents[1]
    dirs = [root] + [here / d for d in ("robots", "kinematics", "control", "hardware")]
    found = [
        f"{path}:{n}"
        for d in dirs
        for path in d.rglob("*.py")
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if re.search(
            r"matplotlib\.use\(|import matplotlib\.pyplot|from matplotlib import pyplot", line
        )
    ]
    assert found == []
