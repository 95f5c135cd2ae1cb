"""The original DIWire byte protocol: markers 126/125/124 + int8, 127 at the end."""

from __future__ import annotations

from bendit.fabrication.lra import ProgramRow
from bendit.hardware.diwire import encode_program


def _row(feed, rotation=0.0, command=0.0, kind="bend", manual=False):
    return ProgramRow(feed, rotation, command, command, kind, feed, manual, "")


def test_small_program_bytes():
    rows = [_row(20, 0, 45), _row(10.4, 180, 30), _row(5, kind="end")]
    assert encode_program(rows) == bytes(
        [126, 20, 125, 45, 126, 10, 125, 256 - 30, 126, 5, 127])


def test_large_moves_split_and_never_look_like_markers():
    data = encode_program([_row(300.0, 35.0, 100.0, manual=True), _row(1, kind="end")])
    assert data == bytes([126, 123, 126, 123, 126, 54, 124, 35, 125, 100, 126, 1, 127])
    values = data[1:-1:2]
    assert not set(values) & {124, 125, 126, 127}


def test_rounding_is_carried_so_totals_stay_exact():
    data = encode_program([_row(0.4, kind="bend"), _row(0.4, kind="bend"), _row(0.4, kind="end")])
    assert data == bytes([126, 1, 127])  # 1.2 mm total feeds as 0 + 1 + 0
