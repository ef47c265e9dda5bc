"""File formats and atomic writes."""

import os

import numpy as np
import pytest

from app.errors import DemonstrationError
from app.io import atomic_write_text, demonstration_csv, parse_demonstration_csv


def test_demonstration_round_trip(course_demo):
    """Writing and parsing a demonstration returns the same numbers exactly."""
    back = parse_demonstration_csv(demonstration_csv(course_demo))
    np.testing.assert_array_equal(back.t, course_demo.t)
    np.testing.assert_array_equal(back.position, course_demo.position)
    np.testing.assert_array_equal(back.stiffness, course_demo.stiffness)


def test_semicolon_delimiter_and_column_order_are_accepted():
    """Columns are found by name, and a ';' separated export is read."""
    text = "stiffness;z;y;x;t\n0;0;0;0;0\n0;1;1;1;1\n0;2;2;2;2\n0;3;3;4;3\n"
    demo = parse_demonstration_csv(text)
    np.testing.assert_array_equal(demo.position[-1], [4, 3, 3])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("\x00\x01binary", "binary"),
        ("t,x,y,z\n", "no data rows"),
        ("t,x,y,z\n0,1,2\n", "has 3 values but the header has 4"),
        ("t,x,y,z,qw\n0,0,0,0,1\n", "orientation needs all of qw, qx, qy, qz"),
    ],
)
def test_bad_text_is_explained(text, message):
    """Malformed CSV text raises DemonstrationError naming the problem."""
    with pytest.raises(DemonstrationError, match=message):
        parse_demonstration_csv(text)


def test_atomic_write_leaves_no_partial_file(tmp_path, monkeypatch):
    """A failure while writing keeps the old content and leaves no temporary file."""
    target = tmp_path / "rec.csv"
    atomic_write_text(target, "old")

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write_text(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["rec.csv"]


def test_too_many_rows_are_refused_without_loading_them(monkeypatch):
    """A file over the row limit (10^7 rows in practice) is refused with a message, not loaded."""
    import app.io.table as store

    monkeypatch.setattr(store, "MAX_ROWS", 1000)
    text = "t,x,y,z,stiffness\n" + "".join(f"{k},0,0,0,0\n" for k in range(1500))
    with pytest.raises(DemonstrationError, match="more than 1000 rows"):
        parse_demonstration_csv(text)
