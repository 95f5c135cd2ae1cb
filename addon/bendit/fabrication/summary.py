"""Per-piece numbers for the workshop: wire to cut, bends, manual steps, bending time.

- Wire to cut: the sum of the rows' feeds, i.e. the developed length with the pin radius
  (pin_radius.py) plus every coil's extra wire.
- Bending time: feed/feed_speed for every row, plus 2·command/bend_speed per bend (bend and
  pin back), plus per machine rotation |rotation|/bend_speed on a bender with a rotation axis
  (``machine.gcode.rotate_axis``, which also makes the turns a two-axis bender leaves to the
  hand), or, on the two-axis kind, pin_cross_deg/bend_speed for a side change (the ducked pin
  crossing the wire, gcode.py). Manual steps (hand rotations,
  coiling, cutting) are not timed. Defaults when the spec gives no speeds: feed 20 mm/s,
  bend 90 °/s (machine.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .gcode import AxisMapping
from .lra import ProgramRow
from .machine import Machine


@dataclass(frozen=True)
class PieceSummary:
    rod: str
    wire_length_m: float
    bends: int
    manual_rotations: int
    coils: int
    bending_time_s: float

    def text(self) -> str:
        return (f"{self.rod}: cut {self.wire_length_m * 1e3:.1f} mm of wire, {self.bends} bends, "
                f"{self.manual_rotations} hand rotations, {self.coils} coils, "
                f"about {self.bending_time_s:.0f} s of bending")


def piece_summary(rod: str, rows: list[ProgramRow], machine: Machine) -> PieceSummary:
    bend_speed_deg_s = math.degrees(machine.bend_speed)
    feed_time = sum(row.feed_mm for row in rows) * 1e-3 / machine.feed_speed
    bend_time = sum(2.0 * row.command_deg for row in rows if row.kind == "bend")
    mapping = AxisMapping.from_machine(machine.gcode)
    by_hand = [row.kind == "bend" and row.manual_rotation and mapping.rotate_axis is None for row in rows]
    turn_time = sum(_turn_deg(row.rotation_deg, mapping) for row, hand in zip(rows, by_hand, strict=True)
                    if row.kind == "bend" and not hand)
    return PieceSummary(
        rod=rod,
        wire_length_m=sum(row.feed_mm for row in rows) * 1e-3,
        bends=sum(row.kind == "bend" and row.angle_deg > 0.0 for row in rows),
        manual_rotations=sum(by_hand),
        coils=sum(row.kind == "coil" for row in rows),
        bending_time_s=feed_time + (bend_time + turn_time) / bend_speed_deg_s,
    )


def _turn_deg(rotation_deg: float, mapping: AxisMapping) -> float:
    """Degrees of axis travel for a machine rotation (as gcode.py moves the axes)."""
    if mapping.rotate_axis is not None:
        return abs(rotation_deg)
    return mapping.pin_cross_deg if abs(rotation_deg) > 90.0 else 0.0
