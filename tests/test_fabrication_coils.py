"""Coil templates in a bend program: each coil's chord is its own row, even back to back."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bendit.fabrication.coils import Coil, collapse_coils
from bendit.fabrication.lra import program_rows
from bendit.fabrication.machine import Machine
from bendit.fabrication.program import bend_program

MACHINE = Machine(d_min=0.007, alpha_max=math.radians(120), wire_radius=0.0005)
LENGTH_MM = 160.0
STRAIGHT = [[x, 0.0, 0.0] for x in np.linspace(0.0, LENGTH_MM / 1e3, 81)]
PARAMS = {"radius": 0.009, "turns": 2.0, "pitch": 0.003}
EXTRA_MM = 2.0 * (math.hypot(2 * math.pi * 9.0, 3.0) - 3.0)  # helix wire beyond its axial run

APART = [(0.1, 0.3), (0.5, 0.7)]
BACK_TO_BACK = [(0.1, 0.3), (0.3, 0.5)]
THREE_BACK_TO_BACK = [(0.0, 0.2), (0.2, 0.4), (0.4, 0.6)]


def _rows(spans: list[tuple[float, float]]) -> list[tuple[str, float]]:
    templates = [{"type": "T11", "s_start": a, "s_end": b, "params": PARAMS} for a, b in spans]
    rod = {"name": "springs", "rest_points": STRAIGHT, "templates": templates}
    return [(row.kind, row.length_mm) for row in program_rows(bend_program(rod, 0, MACHINE), None)]


@pytest.mark.parametrize("spans", [APART, BACK_TO_BACK, THREE_BACK_TO_BACK])
def test_each_coil_row_is_followed_by_its_own_chord(spans):
    # Back to back, the second chord had been merged into the next straight (end 112 mm, not 80).
    rows = _rows(spans)
    coil_rows = [k for k, (kind, _) in enumerate(rows) if kind == "coil"]
    assert len(coil_rows) == len(spans)
    for k, (s_start, s_end) in zip(coil_rows, spans, strict=True):
        assert rows[k][1] == pytest.approx(EXTRA_MM, abs=1e-9)
        assert rows[k + 1][1] == pytest.approx((s_end - s_start) * LENGTH_MM, abs=1e-9)
    assert sum(length for _, length in rows) == pytest.approx(LENGTH_MM + len(spans) * EXTRA_MM, abs=1e-9)


def test_back_to_back_coils_give_the_rows_of_coils_apart_with_no_straight_between():
    kinds, lengths = zip(*_rows(BACK_TO_BACK), strict=True)
    assert kinds == ("bend", "coil", "bend", "coil", "bend", "end")
    assert lengths == pytest.approx((16.0, EXTRA_MM, 32.0, EXTRA_MM, 32.0, 80.0), abs=1e-9)
    # Apart, the same rows with the straight between the coils' chords.
    kinds, lengths = zip(*_rows(APART), strict=True)
    assert kinds == ("bend", "coil", "bend", "bend", "coil", "bend", "end")
    assert lengths == pytest.approx((16.0, EXTRA_MM, 32.0, 32.0, EXTRA_MM, 32.0, 48.0), abs=1e-9)


def test_collapse_coils_gives_each_coil_the_index_of_its_own_chord():
    points = np.array(STRAIGHT)
    coils = [Coil("T11", a, b, **PARAMS) for a, b in THREE_BACK_TO_BACK]
    collapsed, starts = collapse_coils(points, coils)
    for coil, start in zip(coils, starts, strict=True):
        assert collapsed[start][0] == pytest.approx(coil.s_start * LENGTH_MM / 1e3)
        assert collapsed[start + 1][0] == pytest.approx(coil.s_end * LENGTH_MM / 1e3)
