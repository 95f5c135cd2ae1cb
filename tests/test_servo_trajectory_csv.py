"""Reading the servo trajectory CSV: a bad file or field is a one-line error naming the line
and the column, never a number that cannot be sent (NaN, infinity)."""

from __future__ import annotations

import pytest
from bendit.servo.trajectory_csv import TrajectoryCsvError, read_trajectory_csv

HEADER = "frame,time_s,cable,tension_n,length_m,pulse_us,channel,min_us,max_us,flags\n"
GOOD = "1,0,a,1,0.1,1500,0,1000,2000,\n"


@pytest.mark.parametrize("row, message", [
    ("1,0,a,1,0.1,nan,0,1000,2000,", "line 3: pulse_us: 'nan' is not a finite number"),
    ("1,0,a,1,0.1,1500,0,-inf,2000,", "line 3: min_us: '-inf' is not a finite number"),
    ("1,inf,a,1,0.1,1500,0,1000,2000,", "line 3: time_s: 'inf' is not a finite number"),
    ("1,0,a,1,0.1,fast,0,1000,2000,", "line 3: pulse_us: 'fast' is not a number"),
    ("1.5,0,a,1,0.1,1500,0,1000,2000,", "line 3: frame: '1.5' is not an integer"),
    ("1,0", "line 3: the row has fewer columns than the header"),
])
def test_a_bad_field_is_named_by_line_and_column(tmp_path, row, message):
    path = tmp_path / "t.csv"
    path.write_text(HEADER + GOOD + row + "\n")
    with pytest.raises(TrajectoryCsvError) as caught:
        read_trajectory_csv(path)
    assert str(caught.value) == f"{path}: {message}"


def test_a_file_that_is_not_utf8_is_a_clear_error(tmp_path):
    path = tmp_path / "binary.csv"
    path.write_bytes(HEADER.encode() + b"1,0,\xfa\xff,1,0.1,1500,0,1000,2000,\n")
    with pytest.raises(TrajectoryCsvError, match=r"not UTF-8 text \(byte 0xfa\)"):
        read_trajectory_csv(path)
    path.write_bytes(b"\x7fELF\x02\x01\x01\x03\x00\x00\xfa")
    with pytest.raises(TrajectoryCsvError, match="not UTF-8 text"):
        read_trajectory_csv(path)
