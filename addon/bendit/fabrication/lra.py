"""Bend program CSVs: LRA (``length_mm,rotation_deg,angle_deg,command_deg,kind``) and YBC
(``y_mm,b_deg,c_deg``), as fixed by spec-v1, plus columns added at the end:

- ``feed_mm``: what to feed on a pin bender of radius R (pin_radius.py), = length_mm for R = 0;
- ``manual_rotation``: 1 where a two-axis bender (feed + bend with a duckable pin) must pause
  for the wire to be turned by hand about its axis (a spatial piece's rotation that is not
  0° or 180°), else 0;
- ``note``: what to do by hand on that row (the rotation, or the coil's radius, turns, pitch).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

from .errors import FabricationError
from .pin_radius import feed_lengths
from .program import BendProgram, Step
from .springback import SpringbackTable

LRA_HEADER = ("length_mm", "rotation_deg", "angle_deg", "command_deg", "kind")
YBC_HEADER = ("y_mm", "b_deg", "c_deg", "command_deg", "kind")
EXTRA_HEADER = ("feed_mm", "manual_rotation", "note")
# A rotation this close to 0° or 180° needs no pause on a bidirectional two-axis bender.
MACHINE_ROTATION_SLACK = math.radians(0.01)


@dataclass(frozen=True)
class ProgramRow:
    """One row of a bend program, in the units of the files (mm, degrees)."""

    length_mm: float
    rotation_deg: float
    angle_deg: float
    command_deg: float
    kind: str
    feed_mm: float
    manual_rotation: bool
    note: str


def _needs_hand(rotation: float) -> bool:
    off_axis = min(abs(rotation), abs(math.pi - abs(rotation)))
    return off_axis > MACHINE_ROTATION_SLACK


def _note(step: Step) -> str:
    if step.kind == "coil" and step.coil is not None:
        coil = step.coil
        return (f"coil by hand ({coil.template}): radius {coil.radius * 1e3:.2f} mm, "
                f"{coil.turns:g} turns, pitch {coil.pitch * 1e3:.2f} mm; this row's wire is "
                f"extra, wind it together with the next straight")
    if step.kind == "bend" and _needs_hand(step.rotation):
        return f"pause: turn the wire {math.degrees(step.rotation):+.2f} deg about its axis"
    return ""


def program_rows(program: BendProgram, springback: SpringbackTable | None,
                 pin_radius: float = 0.0) -> list[ProgramRow]:
    """Rows of ``program`` with springback-compensated commands and pin-radius feeds."""
    machine_steps = [step for step in program.steps if step.kind != "coil"]
    feeds = iter(feed_lengths([s.length for s in machine_steps],
                              [s.angle for s in machine_steps], pin_radius))
    rows = []
    for number, step in enumerate(program.steps, start=1):
        feed = step.length if step.kind == "coil" else next(feeds)
        command = step.angle
        if springback is not None and step.angle > 0.0:
            try:
                command = springback.command_for(step.angle)
            except FabricationError as exc:  # name the piece and the bend, as the other checks do
                raise FabricationError(f"rod '{program.rod}': bend {number}: {exc} "
                                       "(spec.machine.springback_table)") from None
        rows.append(ProgramRow(
            length_mm=step.length * 1e3,
            rotation_deg=math.degrees(step.rotation),
            angle_deg=math.degrees(step.angle),
            command_deg=math.degrees(command),
            kind=step.kind,
            feed_mm=feed * 1e3,
            manual_rotation=step.kind == "bend" and _needs_hand(step.rotation),
            note=_note(step),
        ))
    return rows


def _fixed(value: float) -> str:
    """Four decimals, without the sign of a value that rounds to zero ("-0.0000")."""
    text = f"{value:.4f}"
    return text[1:] if text == "-0.0000" else text


def _csv(header: tuple[str, ...], rows: list[ProgramRow]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header + EXTRA_HEADER)
    for row in rows:
        writer.writerow([_fixed(row.length_mm), _fixed(row.rotation_deg), _fixed(row.angle_deg),
                         _fixed(row.command_deg), row.kind, _fixed(row.feed_mm),
                         int(row.manual_rotation), row.note])
    return buffer.getvalue()


def lra_csv(rows: list[ProgramRow]) -> str:
    return _csv(LRA_HEADER, rows)


def ybc_csv(rows: list[ProgramRow]) -> str:
    return _csv(YBC_HEADER, rows)
