"""LRA/YBC bend programs rebuild the rest shape by the spec-v1 reconstruction rule."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
from bendit.fabrication.coils import Coil
from bendit.fabrication.errors import FabricationError
from bendit.fabrication.lra import lra_csv, program_rows, ybc_csv
from bendit.fabrication.machine import Machine
from bendit.fabrication.program import bend_program
from bendit.fabrication.springback import DEFAULT_TABLE, load_springback_csv
from emulators.bender import kabsch_rms_max, read_rows, rebuild
from emulators.results import SPATIAL, ZIGZAG, sampled

MACHINE = Machine(d_min=0.007, alpha_max=math.radians(120), wire_radius=0.0005)


def _program(points, templates=(), machine=MACHINE):
    rod = {"name": "piece", "rest_points": points, "templates": list(templates)}
    return bend_program(rod, 0, machine)


def test_planar_zigzag_rebuilds_rest_points_within_a_tenth_of_a_mm():
    rest = sampled(ZIGZAG)
    text = lra_csv(program_rows(_program(rest), None))
    rebuilt = rebuild(read_rows(text))
    assert len(rebuilt) == len(ZIGZAG)  # the 2 mm nodes on each straight were merged
    assert kabsch_rms_max(rebuilt, np.array(ZIGZAG)) < 1e-4


def test_planar_piece_uses_only_rotations_of_0_and_180_and_no_pauses():
    rows = program_rows(_program(sampled(ZIGZAG)), None)
    assert {row.rotation_deg for row in rows} <= {0.0, 180.0}
    assert [row.rotation_deg for row in rows[:3]] == [0.0, 180.0, 180.0]  # sides alternate
    assert not any(row.manual_rotation for row in rows)
    assert [row.kind for row in rows] == ["bend", "bend", "bend", "end"]


def test_spatial_piece_rebuilds_with_signed_rotations_and_marks_hand_rotations():
    program = _program(sampled(SPATIAL))
    assert not program.planar
    rows = program_rows(program, None)
    rebuilt = rebuild(read_rows(lra_csv(rows)))
    assert kabsch_rms_max(rebuilt, np.array(SPATIAL)) < 1e-4
    turned = [row for row in rows if row.kind == "bend" and row.rotation_deg not in (0.0, 180.0)]
    assert turned and all(row.manual_rotation and "turn the wire" in row.note for row in turned)


def test_mirror_image_reverses_the_rotation_sign():
    mirrored = (np.array(sampled(SPATIAL)) * [1, 1, -1]).tolist()
    original = program_rows(_program(sampled(SPATIAL)), None)
    flipped = program_rows(_program(mirrored), None)
    for a, b in zip(original[1:-1], flipped[1:-1], strict=True):
        assert a.rotation_deg == pytest.approx(-b.rotation_deg, abs=1e-6)


def test_ybc_carries_the_same_numbers_under_its_own_headers():
    rows = program_rows(_program(sampled(SPATIAL)), None)
    lra = list(csv.DictReader(io.StringIO(lra_csv(rows))))
    ybc = list(csv.DictReader(io.StringIO(ybc_csv(rows))))
    assert list(ybc[0])[:3] == ["y_mm", "b_deg", "c_deg"]
    assert list(lra[0])[:5] == ["length_mm", "rotation_deg", "angle_deg", "command_deg", "kind"]
    for a, b in zip(lra, ybc, strict=True):
        assert (a["length_mm"], a["rotation_deg"], a["angle_deg"]) == (
            b["y_mm"], b["b_deg"], b["c_deg"])


def test_command_column_is_the_springback_inverse():
    table = load_springback_csv(DEFAULT_TABLE, 0.0005)
    rows = program_rows(_program(sampled(ZIGZAG)), table)
    for row in rows:
        if row.kind == "bend":
            assert row.command_deg > row.angle_deg
            achieved = math.degrees(table.achieved_for(math.radians(row.command_deg)))
            assert achieved == pytest.approx(row.angle_deg, abs=1e-6)
        else:
            assert row.command_deg == 0.0


def test_coil_template_becomes_a_manual_row_with_its_extra_wire():
    rest = sampled([[0, 0, 0], [0.03, 0, 0], [0.05, 0.02, 0], [0.09, 0.02, 0]])
    template = {"type": "T10", "s_start": 0.6, "s_end": 0.8,
                "params": {"radius": 0.003, "turns": 4, "pitch": 0.0015}}
    program = _program(rest, [template])
    rows = program_rows(program, None)
    coil_rows = [row for row in rows if row.kind == "coil"]
    assert len(coil_rows) == 1
    coil = Coil("T10", 0.6, 0.8, 0.003, 4, 0.0015)
    chord_index = rows.index(coil_rows[0]) + 1
    chord_mm = rows[chord_index].length_mm
    assert coil_rows[0].length_mm == pytest.approx(coil.wire_length() * 1e3 - chord_mm, abs=1e-6)
    assert "radius 3.00 mm, 4 turns, pitch 1.50 mm" in coil_rows[0].note
    # The machine-made shape, coil rows skipped, is still the rest polyline.
    rebuilt = rebuild(read_rows(lra_csv(rows)))
    assert kabsch_rms_max(rebuilt, program.points) < 1e-4
    assert len(program.points) == 6  # the coil's ends split the last straight


def test_coil_without_its_parameters_names_the_json_path():
    template = {"type": "T9", "s_start": 0.2, "s_end": 0.4, "params": {"radius": 0.003}}
    with pytest.raises(FabricationError, match=r"rods\[0\]\.templates\[0\]\.params\.turns"):
        _program(sampled(ZIGZAG), [template])


def test_pin_radius_feeds_add_up_to_the_developed_length():
    radius = 0.003
    program = _program(sampled(ZIGZAG), machine=MACHINE)
    rows = program_rows(program, None, pin_radius=radius)
    sharp = sum(row.length_mm for row in rows)
    angles = [math.radians(row.angle_deg) for row in rows if row.kind == "bend"]
    expected = sharp - sum(2e3 * radius * math.tan(a / 2) - 1e3 * radius * a for a in angles)
    assert sum(row.feed_mm for row in rows) == pytest.approx(expected, abs=1e-9)
