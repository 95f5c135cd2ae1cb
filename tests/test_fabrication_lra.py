"""LRA/YBC bend programs rebuild the rest shape by the spec-v1 reconstruction rule."""

from __future__ import annotations

import csv
import dataclasses
import io
import math

import numpy as np
import pytest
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


def _coiled_rod(radius: float, turns: int, pitch: float) -> tuple[list[list[float]], dict, float]:
    """A 30 mm straight, a 20 mm coil template (3 mm lead, the helix, the other lead), 30 mm
    straight; returns the rest points, the template and the wire's true length."""
    lead, length = 0.003, 0.020
    t = np.linspace(0.0, 2 * math.pi * turns, 24 * turns + 1)
    helix = np.c_[0.03 + lead + pitch * t / (2 * math.pi), radius * (1 - np.cos(t)), radius * np.sin(t)]
    points = np.vstack([[[0, 0, 0], [0.03, 0, 0]], helix, [[0.05, 0, 0], [0.08, 0, 0]]])
    arc = np.r_[0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    template = {"type": "T9", "s_start": float(arc[1] / arc[-1]), "s_end": float(arc[-2] / arc[-1]),
                "params": {"radius": radius, "turns": turns, "pitch": pitch}}
    true_length = 0.06 + (length - turns * pitch) + turns * math.hypot(2 * math.pi * radius, pitch)
    return points.tolist(), template, true_length


def test_a_coils_rows_feed_the_whole_wire_leads_and_helix():
    points, template, true_length = _coiled_rod(0.002, 4, 0.0015)
    rows = program_rows(_program(points, [template]), None)
    (coil_row,) = [row for row in rows if row.kind == "coil"]
    helix_mm = 4 * math.hypot(2 * math.pi * 2.0, 1.5)
    assert coil_row.length_mm == pytest.approx(helix_mm - 4 * 1.5, abs=1e-9)  # beyond its axial run
    assert "radius 2.00 mm, 4 turns, pitch 1.50 mm" in coil_row.note
    # Every feed together is the designed wire (its polygonal helix is 0.3 % short of the true one).
    assert sum(row.length_mm for row in rows) == pytest.approx(true_length * 1e3, abs=1e-6)
    # The machine-made shape, coil rows skipped, is the rest polyline with the coil as its chord.
    program = _program(points, [template])
    rebuilt = rebuild(read_rows(lra_csv(program_rows(program, None))))
    assert kabsch_rms_max(rebuilt, program.points) < 1e-4
    assert program.points.tolist() == [[0, 0, 0], [0.03, 0, 0], [0.05, 0, 0], [0.08, 0, 0]]


def test_coil_without_its_parameters_names_the_json_path():
    template = {"type": "T9", "s_start": 0.2, "s_end": 0.4, "params": {"radius": 0.003}}
    with pytest.raises(FabricationError, match=r"rods\[0\]\.templates\[0\]\.params\.turns"):
        _program(sampled(ZIGZAG), [template])


@pytest.mark.parametrize("name, value", [("turns", float("nan")), ("turns", float("inf")), ("radius", 0.0),
                                         ("pitch", True), ("radius", 1e300)])
def test_a_coil_parameter_that_is_not_a_finite_positive_number_is_refused(name, value):
    # NaN and infinite turns had given a coil row with no extra wire (and "nan turns" in its note).
    params = {"radius": 0.002, "turns": 4, "pitch": 0.0015, name: value}
    template = {"type": "T9", "s_start": 0.2, "s_end": 0.4, "params": params}
    where = rf"rods\[0\]\.templates\[0\]\.params\.{name}"
    with pytest.raises(FabricationError, match=rf"{where}: missing or not a number in \(0, "):
        _program(sampled(ZIGZAG), [template])


def test_no_value_is_written_as_minus_zero():
    rows = program_rows(_program(sampled(ZIGZAG)), None)
    rows = [dataclasses.replace(rows[0], rotation_deg=-1e-9), *rows[1:]]
    assert "-0.0000" not in lra_csv(rows)
    assert lra_csv(rows).splitlines()[1].split(",")[1] == "0.0000"


def test_pin_radius_feeds_add_up_to_the_developed_length():
    radius = 0.003
    program = _program(sampled(ZIGZAG), machine=MACHINE)
    rows = program_rows(program, None, pin_radius=radius)
    sharp = sum(row.length_mm for row in rows)
    angles = [math.radians(row.angle_deg) for row in rows if row.kind == "bend"]
    expected = sharp - sum(2e3 * radius * math.tan(a / 2) - 1e3 * radius * a for a in angles)
    assert sum(row.feed_mm for row in rows) == pytest.approx(expected, abs=1e-9)
