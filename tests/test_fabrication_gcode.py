"""G-code bend programs: configurable axes and units, G91, one axis per line."""

from __future__ import annotations

import math
import re

import pytest
from bendit.fabrication.errors import FabricationError
from bendit.fabrication.gcode import gcode_program
from bendit.fabrication.lra import program_rows
from bendit.fabrication.machine import Machine
from bendit.fabrication.program import bend_program
from emulators.results import SPATIAL, ZIGZAG, sampled

MOVE = re.compile(r"G1 ([A-Z])(-?[\d.]+) F[\d.]+")


def _gcode(corners, **gcode):
    machine = Machine(d_min=0.007, alpha_max=math.radians(120), wire_radius=0.0005, gcode=gcode,
                      feed_speed=0.01, bend_speed=math.radians(60))
    rows = program_rows(bend_program({"name": "p", "rest_points": sampled(corners)}, 0, machine),
                        None)
    return rows, gcode_program("p", rows, machine).splitlines()


def _moves(lines):
    return [(m.group(1), float(m.group(2))) for line in lines if (m := MOVE.match(line))]


def test_relative_moves_one_axis_per_line_in_configured_units():
    rows, lines = _gcode(ZIGZAG, feed_axis="Y", bend_axis="X", units_per_mm=2.0,
                         units_per_deg=0.5)
    first_move = next(line for line in lines if line.startswith("G1"))
    assert "G91" in lines and lines.index("G91") < lines.index(first_move)
    assert lines[-1] == "M2"
    for line in lines:
        code = line.split(";")[0]
        assert len(re.findall(r"\b[XYZABCUVW]-?\d", code)) <= 1
        assert len(line) < 80
    moves = _moves(line for line in lines if "other side" not in line)
    feeds = [amount for axis, amount in moves if axis == "Y"]
    assert feeds == pytest.approx([2.0 * row.feed_mm for row in rows], abs=1e-3)
    bends = [amount for axis, amount in moves if axis == "X"]
    # Bend, then the pin back; sides alternate on the planar zig-zag (pin ducked in between).
    expected = []
    for row, side in zip(rows[:3], [1, -1, 1], strict=True):
        expected += [side * 0.5 * row.command_deg, -side * 0.5 * row.command_deg]
    assert bends == pytest.approx(expected, abs=1e-3)
    assert lines.count("M9") == 2 and lines.count("M8") == 3  # raised first, two side changes
    first_feed = next(line for line in lines if line.startswith("G1 Y"))
    assert first_feed.endswith(" F1200")  # 10 mm/s = 600 mm/min, at 2 units/mm
    first_bend = next(line for line in lines if line.startswith("G1 X"))
    assert " F1800 " in first_bend  # 60 °/s = 3600 °/min, at 0.5 units/°


def test_the_pin_is_raised_first_and_crosses_the_wire_ducked_at_each_side_change():
    rows, lines = _gcode(ZIGZAG, units_per_deg=0.5)
    assert lines[1:4] == ["G21", "G91", "M8"]  # GRBL boots with the coolant pin (solenoid) off
    changes = [i for i, line in enumerate(lines) if line == "M9"]
    crossings = [_moves([lines[i + 1]]) for i in changes]
    assert crossings == [[("Z", 30.0)], [("Z", -30.0)]]  # 60 deg at 0.5 units/deg, then back
    assert all(lines[i + 2] == "M8" for i in changes)
    # After a crossing, the bend pushes the other way: against the crossing's direction.
    bend_after = _moves([next(line for line in lines[changes[0]:] if "; bend" in line)])
    assert bend_after[0][1] < 0
    _, by_firmware = _gcode(ZIGZAG, pin_cross_deg=0)
    assert sum("other side of the wire (by the firmware)" in line for line in by_firmware) == 2
    assert not [m for m in _moves(by_firmware) if m[0] == "Z" and abs(m[1]) == 60.0]


def test_two_axis_machine_pauses_for_hand_rotations():
    rows, lines = _gcode(SPATIAL)
    pauses = [line for line in lines if line.startswith("M0")]
    assert len(pauses) == sum(row.manual_rotation for row in rows) > 0
    assert "turn the wire" in pauses[0]


def test_rotate_axis_turns_the_wire_instead_of_pausing():
    rows, lines = _gcode(SPATIAL, rotate_axis="A", pin_up="M3", pin_down="M5")
    assert not any(line.startswith("M0") for line in lines)
    turns = [amount for axis, amount in _moves(lines) if axis == "A"]
    assert turns == pytest.approx([r.rotation_deg for r in rows if r.rotation_deg != 0], abs=1e-3)


def test_unknown_or_clashing_mapping_is_refused():
    with pytest.raises(FabricationError, match=r"spec\.machine\.gcode\.feed_rate: unknown"):
        _gcode(ZIGZAG, feed_rate=100)
    with pytest.raises(FabricationError, match="must differ"):
        _gcode(ZIGZAG, feed_axis="X", bend_axis="X")


@pytest.mark.parametrize("breaker", ["\n", "\r", "\x0b", "\x85", "\u2028"])
def test_a_line_break_in_the_rod_name_stays_inside_the_header_comment(breaker):
    from bendit.hardware.grbl import program_lines

    rows, _ = _gcode(ZIGZAG)
    machine = Machine(d_min=0.007, alpha_max=math.radians(120), wire_radius=0.0005)
    text = gcode_program(f"zig{breaker}G1 X500 F9000", rows, machine)
    assert text.splitlines()[:3] == ["; Bend-It bend program, rod zig_G1 X500 F9000", "G21", "G91"]
    assert [line.text for line in program_lines(text)][:2] == ["G21", "G91"]


def test_every_line_fits_grbls_80_byte_buffer_with_a_long_multibyte_name():
    rows, _ = _gcode(ZIGZAG)
    machine = Machine(d_min=0.007, alpha_max=math.radians(120), wire_radius=0.0005)
    text = gcode_program("é" * 70, rows, machine)
    assert max(len(line.encode()) for line in text.splitlines()) <= 79  # was 132 bytes
    assert text.splitlines()[0].startswith("; Bend-It bend program, rod __")


@pytest.mark.parametrize("name", ["stop!", "why?", "go~", "Fingér", "a\u0084b", "\u00a0lamp"])
def test_a_rod_name_puts_no_grbl_real_time_command_into_the_header_comment(name):
    # '!' in a comment held the machine mid-program; UTF-8 bytes >= 0x80 are GRBL's extended
    # real-time commands (0x84 safety door, 0xA0 flood coolant: the pin solenoid).
    rows, _ = _gcode(ZIGZAG)
    machine = Machine(d_min=0.007, alpha_max=math.radians(120), wire_radius=0.0005)
    header = gcode_program(name, rows, machine).encode().split(b"\n", 1)[0]
    assert all(0x20 <= byte < 0x7F and byte not in b"!~?" for byte in header), header
    assert header.startswith(b"; Bend-It bend program, rod ") and len(header) == 28 + len(name)


@pytest.mark.parametrize(("gcode", "message"), [
    ({"pin_down": "M9\nG1 X500 F9999"}, r"spec\.machine\.gcode\.pin_down: must be one line"),
    ({"pin_up": "M8\r"}, r"spec\.machine\.gcode\.pin_up: must be one line"),
    ({"pin_up": "M8 ; " + "x" * 80}, r"spec\.machine\.gcode\.pin_up: 85 bytes; GRBL takes at most 79"),
    ({"pin_up": "M8 ; up!"}, r"spec\.machine\.gcode\.pin_up: holds '!'; only printable ASCII without ! ~ \?"),
    ({"pin_down": "M9 ; bas à gauche"}, r"spec\.machine\.gcode\.pin_down: holds 'à'"),
    ({"units_per_mm": 1e60}, r"rod 'p': \d+ G-code line\(s\) longer than GRBL's 79 bytes, the first 1\d\d bytes"),
    # the bend moves carry comments: the command itself had been cut to 79 bytes, F and all
    ({"units_per_deg": 1e35}, r"rod 'p': \d+ G-code line\(s\) longer than GRBL's 79 bytes"),
])
def test_a_line_grbl_could_not_take_or_a_raw_line_holding_two_is_refused(gcode, message):
    # A pin line with a line break had put an extra motion into the program; a huge unit scale
    # had written 132-byte moves that send-gcode then refused.
    with pytest.raises(FabricationError, match=message):
        _gcode(ZIGZAG, **gcode)


@pytest.mark.parametrize("corners", ["zigzag", "spatial"])
@pytest.mark.parametrize("rotate_axis", [None, "A"])
def test_the_summarys_bending_time_is_the_gcodes_travel_at_its_rates(rotate_axis, corners):
    """ZIGZAG changes side at every bend: a two-axis bender's ducked pin crosses the wire by
    pin_cross_deg there (it had been timed as a 180° turn), a bender with a rotation axis turns
    the wire 180°. SPATIAL's other turns are the hand's on a two-axis bender (untimed, counted)
    and the rotation axis's otherwise (they had been left out of its time)."""
    from bendit.fabrication.summary import piece_summary

    gcode = {"rotate_axis": rotate_axis} if rotate_axis else {}
    machine = Machine(d_min=0.007, alpha_max=math.radians(120), wire_radius=0.0005, gcode=gcode,
                      feed_speed=0.01, bend_speed=math.radians(60))
    shape = {"zigzag": ZIGZAG, "spatial": SPATIAL}[corners]
    rows = program_rows(bend_program({"name": "p", "rest_points": sampled(shape)}, 0, machine), None)
    text = gcode_program("p", rows, machine)
    timed = re.compile(r"G1 [A-Z](-?[\d.]+) F([\d.]+)")
    moves = [m for line in text.splitlines() if (m := timed.match(line))]
    minutes = sum(abs(float(m.group(1))) / float(m.group(2)) for m in moves)
    summary = piece_summary("p", rows, machine)
    assert summary.bending_time_s == pytest.approx(60.0 * minutes, rel=1e-3)
    assert summary.manual_rotations == text.count("M0 ")
    assert any(abs(row.rotation_deg) == 180.0 for row in rows) or corners == "spatial"
    assert summary.manual_rotations > 0 or corners == "zigzag" or rotate_axis
