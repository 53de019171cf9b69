"""The shared CSV table reader: every bad line reported, with the file's own line numbers."""

from __future__ import annotations

from pathlib import Path

import pytest

from tan_gis._csvio import raise_problems, read_table
from tan_gis._errors import FileFormatError
from tan_gis.navigation.io import read_waypoints


def test_bad_lines_keep_the_file_line_numbers(tmp_path: Path) -> None:
    p = tmp_path / "t.csv"
    p.write_text("name,x,y\n# a comment\na,1,2\nb,nan,2\n\nc,3\nd,4,zz\n")
    rows, problems = read_table(p, "test", ("name", "x", "y"), ("x", "y"), comment="#")
    assert rows == [(3, {"name": "a", "x": "1", "y": "2"}, {"x": 1.0, "y": 2.0})]
    assert problems == [
        "line 4: x = 'nan' is not finite",
        "line 6: 2 fields, expected 3",
        "line 7: y = 'zz' is not a number",
    ]
    with pytest.raises(FileFormatError, match=r"t.csv: 3 bad line\(s\): line 4"):
        raise_problems(p, "test", problems, n_rows=len(rows))
    with pytest.raises(FileFormatError, match="no data lines"):
        raise_problems(p, "test", [], n_rows=0)


def test_header_and_file_errors(tmp_path: Path) -> None:
    p = tmp_path / "t.csv"
    p.write_text("name,x\n")
    with pytest.raises(FileFormatError, match=r"column\(s\) \['y'\] missing"):
        read_table(p, "test", ("name", "x", "y"), ("x",))
    with pytest.raises(FileFormatError, match="does not exist"):
        read_table(tmp_path / "none.csv", "test", ("x",), ("x",))
    p.write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(FileFormatError, match="cannot be read"):
        read_table(p, "test", ("x",), ("x",))


def test_waypoint_errors_point_at_the_right_line(tmp_path: Path) -> None:
    p = tmp_path / "wp.csv"
    p.write_text(
        "lat_deg,lon_deg,alt_agl_m,speed_m_s\n# start\n-34.9,138.6,300,25\n# turn\n-34.9,138.7,-5,25\n"
    )
    with pytest.raises(FileFormatError, match="line 5"):
        read_waypoints(p)


def test_an_unclosed_quote_is_its_lines_problem(tmp_path: Path) -> None:
    # one csv.reader over the whole text would read the open quote on into the next lines (and
    # the rows would no longer match the lines): each line is parsed on its own
    p = tmp_path / "t.csv"
    p.write_text('name,x\na,1\n"b,2\nc,3\n"d" ,4\n')
    rows, problems = read_table(p, "test", ("name", "x"), ("x",))
    # a space after a closing quote reads as before (the lenient reader's "d" plus the space)
    assert [(r[0], r[1]["name"]) for r in rows] == [(2, "a"), (4, "c"), (5, "d")]
    assert problems == ["line 3: a quote is not closed"]
    p.write_text('"name,x\na,1\n')
    with pytest.raises(FileFormatError, match=r"line 1 \(the header\) has an unclosed quote"):
        read_table(p, "test", ("name", "x"), ("x",))
