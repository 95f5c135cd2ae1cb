"""The original DIWire bender's serial protocol (diwire/DIWire-Bender; notes-fabrication §2).

Binary, 9600 baud. Each move is a marker byte followed by one signed 8-bit value:

- ``126`` (0x7E) feed, value in mm;
- ``125`` (0x7D) bend, value in degrees, the sign choosing the side (the firmware ducks the
  pin with its solenoid when the sign flips);
- ``124`` (0x7C) z-rotate the bend head, value in degrees;
- ``127`` (0x7F) end of program (no value).

Values are kept within ±123, so a value byte (0x00–0x7B, or 0x85–0xFF for negatives) is never
mistaken for a marker; a larger move is split into several. Rounding to whole units is carried
forward, so the total of each axis stays within half a unit of the wanted total. The value
units follow the DIWire sketches (mm and degrees) but are not documented by the project:
check them on the machine. Rows come from lra.py: ``feed_mm``, ``command_deg``; a 180°
rotation on a planar piece is a bend to the other side, any other rotation is a z-rotation.
"""

from __future__ import annotations

from ..fabrication.lra import ProgramRow

FEED, BEND, Z_ROTATE, END = 126, 125, 124, 127
MAX_VALUE = 123


def _moves(marker: int, amount: int) -> bytes:
    """``amount`` (whole units) as marker + int8 pairs of at most ±123 each."""
    out = bytearray()
    while amount != 0:
        step = max(-MAX_VALUE, min(MAX_VALUE, amount))
        out += bytes([marker, step & 0xFF])
        amount -= step
    return bytes(out)


class _Rounder:
    """Whole units of a running total, so rounding errors do not add up."""

    def __init__(self) -> None:
        self.wanted = 0.0
        self.sent = 0

    def take(self, amount: float) -> int:
        self.wanted += amount
        step = round(self.wanted) - self.sent
        self.sent += step
        return step


def encode_program(rows: list[ProgramRow]) -> bytes:
    """The DIWire byte stream for one rod's rows, ending with the end marker."""
    feed, bend, turn = _Rounder(), _Rounder(), _Rounder()
    side = 1
    out = bytearray()
    for row in rows:
        out += _moves(FEED, feed.take(row.feed_mm))
        if row.kind != "bend":
            continue
        if not row.manual_rotation and abs(row.rotation_deg) > 90.0:
            side = -side
        elif row.manual_rotation:
            out += _moves(Z_ROTATE, turn.take(row.rotation_deg))
        if row.angle_deg > 0.0:
            out += _moves(BEND, side * bend.take(row.command_deg))
    out.append(END)
    return bytes(out)
