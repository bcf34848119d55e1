"""Line numbers in the errors of hexkit.motion.reference_csv: counted from 1 as an editor shows the file,
header, comments and blank lines included."""

from __future__ import annotations

import pytest

from hexkit.errors import ReferenceFileError
from hexkit.motion.reference_csv import read_pose_csv

ROWS = ["0,0,0,0,0,0,0", "0.1,0.01,0,0,0,0,0", "0.2,0.02,0,0,0,0,0", "0.3,0.03,0,0,0,0,0", "0.4,0.04,0,0,0,0,0"]


def _file(tmp_path, rows, head=("# a comment", "", "t,x,y,z,roll,pitch,yaw")):
    path = tmp_path / "ref.csv"
    path.write_text("\n".join([*head, *rows[:2], "", "# between rows", *rows[2:]]) + "\n")
    return path


@pytest.mark.parametrize("row, bad, column", [(0, "0,abc,0,0,0,0,0", "x"), (3, "0.3,0.03,0,nan,0,0,0", "z"),
                                              (4, "0.25,0.04,0,0,0,0,0", "t")])
def test_error_names_the_line_an_editor_shows(tmp_path, row, bad, column):
    """A bad value in data row ``row`` is reported at the file line where it stands (found here
    by searching the written text, 1-based), with its column."""
    rows = list(ROWS)
    rows[row] = bad
    path = _file(tmp_path, rows)
    line = path.read_text().splitlines().index(bad) + 1
    with pytest.raises(ReferenceFileError) as info:
        read_pose_csv(path)
    assert info.value.line == line and info.value.column == column
    assert f"line {line}, column '{column}'" in str(info.value)


def test_first_data_row_is_line_2_without_comments(tmp_path):
    """With the header on line 1 and no comments, the first data row is line 2 (not row 0)."""
    path = tmp_path / "ref.csv"
    path.write_text("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,zero,0\n" + "\n".join(ROWS[1:]) + "\n")
    with pytest.raises(ReferenceFileError, match=r"line 2, column 'pitch'"):
        read_pose_csv(path)
