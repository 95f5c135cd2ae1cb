"""G-code for a feed/bend(/rotate) wire bender: relative moves (G91), one axis per line.

There is no standard axis mapping for wire benders (notes-fabrication.md §2), so it comes from
``spec.machine.gcode``: ``feed_axis``, ``bend_axis``, ``rotate_axis`` (letters),
``units_per_mm`` (feed axis units per mm of wire), ``units_per_deg`` (bend and rotate axis
units per degree), ``pin_up`` / ``pin_down`` (raw lines that raise and duck the bend pin),
``pin_cross_deg`` (bend-axis travel that takes the ducked pin across the wire).

The program raises the pin first (a GRBL boots with the coolant pin, the solenoid, off). Each
row becomes: feed ``feed_mm`` (pin-radius corrected); rotate; bend to ``command_deg``
(springback compensated) and bring the pin back. Without a ``rotate_axis`` the machine is the
two-axis kind: a 180° rotation is a bend the other way (duck the pin, move it across the wire
by ``pin_cross_deg``, raise it, bend with the opposite sign) and any other rotation is an
``M0`` pause for turning the wire by hand. Feed rates come from ``machine.feed_speed`` and
``machine.bend_speed_deg_s``.
Lines stay within GRBL's 80-byte line buffer (79 bytes of UTF-8); comments start with ``;``.
Names from the spec go into comments only through ``comment_text``, so a rod name with a line
break cannot start a line that a streamer would send as a command, nor hold a byte GRBL acts on
at once wherever it comes (``!``, ``~``, ``?``, and every byte >= 0x80 in GRBL 1.1).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from .errors import FabricationError
from .lra import ProgramRow
from .machine import Machine

GCODE_KEYS = ("feed_axis", "bend_axis", "rotate_axis", "units_per_mm", "units_per_deg",
              "pin_up", "pin_down", "pin_cross_deg")
MAX_LINE_BYTES = 79  # GRBL's line buffer is 80 bytes with the terminator
# Outside printable ASCII, or a real-time command: GRBL takes these from the stream even inside a
# comment (a UTF-8 byte >= 0x80 is an extended real-time command: 0x84 safety door, 0xA0 coolant).
_UNSAFE_IN_COMMENT = re.compile(r"[^ -~]|[!~?]")


def _clip(line: str) -> str:
    """``line`` cut to MAX_LINE_BYTES in UTF-8, never inside a character."""
    return line.encode()[:MAX_LINE_BYTES].decode(errors="ignore")


@dataclass(frozen=True)
class AxisMapping:
    feed_axis: str = "X"
    bend_axis: str = "Z"
    rotate_axis: str | None = None  # None: a two-axis bender with a duckable pin
    units_per_mm: float = 1.0
    units_per_deg: float = 1.0
    pin_up: str = "M8"  # GRBL has no general outputs: the coolant pin drives the solenoid
    pin_down: str = "M9"
    # From its rest on one side of the wire to the other, ducked: WireBenderSW parks the pin at
    # ±30° (notes-fabrication §2). 0 where the firmware moves it across itself.
    pin_cross_deg: float = 60.0

    @classmethod
    def from_machine(cls, gcode: dict[str, Any]) -> AxisMapping:
        unknown = sorted(set(gcode) - set(GCODE_KEYS))
        if unknown:
            raise FabricationError(f"spec.machine.gcode.{unknown[0]}: unknown field")
        mapping = cls(**gcode)
        axes = [mapping.feed_axis, mapping.bend_axis, mapping.rotate_axis]
        used = [axis for axis in axes if axis is not None]
        if len(set(used)) != len(used):
            raise FabricationError("spec.machine.gcode: feed, bend and rotate axes must differ")
        for key in ("pin_up", "pin_down"):
            _check_raw_line(f"spec.machine.gcode.{key}", getattr(mapping, key))
        return mapping


def _check_raw_line(where: str, line: str) -> None:
    """A raw line from the spec goes out as it is: one line, within GRBL's buffer."""
    if not line.isprintable():
        raise FabricationError(f"{where}: must be one line (it holds a line break or a control "
                               f"character): {line!r}")
    if (odd := _UNSAFE_IN_COMMENT.search(line)) is not None:
        raise FabricationError(f"{where}: holds {odd.group()!r}; only printable ASCII without ! ~ ? (GRBL "
                               f"takes those and every byte >= 0x80 as real-time commands, in comments too): "
                               f"{line!r}")
    if len(line.encode()) > MAX_LINE_BYTES:
        raise FabricationError(f"{where}: {len(line.encode())} bytes; GRBL takes at most {MAX_LINE_BYTES}")


def comment_text(text: str) -> str:
    """``text`` safe inside a ``;`` comment: every character outside printable ASCII (so every
    line break ``str.splitlines`` knows: CR, LF, VT, FF, NEL, U+2028/9) and every real-time
    command ``!``, ``~``, ``?`` becomes ``_``."""
    return _UNSAFE_IN_COMMENT.sub("_", text)


def _number(value: float) -> str:
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _move(axis: str, amount: float, rate: float, comment: str = "") -> str:
    """A move; its comment is cut to fit GRBL's line, the command never (one too long for the
    line is refused whole by _check_line_lengths)."""
    line = f"G1 {axis}{_number(amount)} F{_number(rate)}"
    if not comment or len(f"{line} ; ".encode()) >= MAX_LINE_BYTES:
        return line
    return _clip(f"{line} ; {comment}")


def _cross(mapping: AxisMapping, side: float, rate: float) -> list[str]:
    """The ducked pin's move to the other side, against the coming bends' direction."""
    if mapping.pin_cross_deg == 0:
        return ["; pin to the other side of the wire (by the firmware)"]
    travel = -side * mapping.pin_cross_deg * mapping.units_per_deg
    return [_move(mapping.bend_axis, travel, rate, "pin to the other side of the wire")]


def gcode_program(rod: str, rows: list[ProgramRow], machine: Machine) -> str:
    """The G-code text for one rod's rows."""
    mapping = AxisMapping.from_machine(machine.gcode)
    feed_rate = machine.feed_speed * 1e3 * 60.0 * mapping.units_per_mm  # units/min
    turn_rate = math.degrees(machine.bend_speed) * 60.0 * mapping.units_per_deg
    lines = [_clip(f"; Bend-It bend program, rod {comment_text(rod)}"), "G21", "G91",
             mapping.pin_up]
    side = 1.0
    for number, row in enumerate(rows, start=1):
        lines.append(f"; row {number}: {row.kind}")
        if row.kind == "coil":
            lines.append(_move(mapping.feed_axis, row.feed_mm * mapping.units_per_mm, feed_rate,
                               "extra wire for a coil wound by hand"))
            continue
        lines.append(_move(mapping.feed_axis, row.feed_mm * mapping.units_per_mm, feed_rate))
        if row.kind == "end":
            lines.append("; cut the wire here")
            continue
        rotation = row.rotation_deg
        if mapping.rotate_axis is not None and abs(rotation) > 1e-9:
            lines.append(_move(mapping.rotate_axis, rotation * mapping.units_per_deg, turn_rate))
        elif row.manual_rotation:
            lines.append(f"M0 ; turn the wire {rotation:+.2f} deg by hand, then resume")
        elif abs(rotation) > 90.0:
            side = -side
            lines += [mapping.pin_down, *_cross(mapping, side, turn_rate), mapping.pin_up]
        if row.angle_deg > 0.0:
            command = side * row.command_deg * mapping.units_per_deg
            lines.append(_move(mapping.bend_axis, command, turn_rate, f"bend {row.angle_deg:.2f}"))
            lines.append(_move(mapping.bend_axis, -command, turn_rate, "pin back"))
    lines.append("M2")
    _check_line_lengths(rod, lines)
    return "\n".join(lines) + "\n"


def _check_line_lengths(rod: str, lines: list[str]) -> None:
    """Moves carry no comment to clip: a huge unit scale or rate gives a line GRBL cannot hold."""
    long = [line for line in lines if len(line.encode()) > MAX_LINE_BYTES]
    if long:
        raise FabricationError(
            f"rod '{rod}': {len(long)} G-code line(s) longer than GRBL's {MAX_LINE_BYTES} bytes, the "
            f"first {len(long[0].encode())} bytes ({long[0][:40]}...): lower spec.machine.gcode."
            "units_per_mm / units_per_deg or machine.feed_speed / bend_speed_deg_s")

