"""Springback table: monotone PCHIP forward map, exact inverse, CSV loading."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bendit.fabrication.errors import FabricationError
from bendit.fabrication.machine import Machine
from bendit.fabrication.springback import (
    DEFAULT_TABLE,
    load_springback_csv,
    machine_springback,
    table_from_pairs,
)

# A measured-looking table: strong springback at small angles, less at large ones.
PAIRS = [[0, 0], [15, 5], [30, 19], [60, 50], [90, 82], [120, 113], [150, 144]]


def test_forward_map_passes_through_the_table_and_is_monotone():
    table = table_from_pairs(PAIRS)
    for commanded, achieved in PAIRS:
        assert math.degrees(table.achieved_for(math.radians(commanded))) == pytest.approx(achieved)
    dense = [table.achieved_for(c) for c in np.linspace(0, math.radians(150), 2001)]
    assert np.all(np.diff(dense) > 0)


def test_inverse_is_monotone_and_round_trips():
    table = table_from_pairs(PAIRS)
    wanted = np.linspace(0, math.radians(144), 500)
    commands = [table.command_for(a) for a in wanted]
    assert np.all(np.diff(commands) > 0)
    for angle, command in zip(wanted, commands, strict=True):
        assert table.achieved_for(command) == pytest.approx(angle, abs=1e-10)
    assert math.degrees(table.command_for(math.radians(50))) == pytest.approx(60.0)


def test_angle_outside_the_table_is_refused():
    with pytest.raises(FabricationError, match="outside the achievable range"):
        table_from_pairs(PAIRS).command_for(math.radians(170))


def test_non_monotone_table_is_refused():
    with pytest.raises(FabricationError, match="strictly increase"):
        table_from_pairs([[0, 0], [30, 25], [60, 20]])


def test_user_csv_loads_with_comments(tmp_path):
    path = tmp_path / "mine.csv"
    path.write_text("# my bender, 1 mm spring steel\ncommanded_deg,achieved_deg\n"
                    + "".join(f"{c},{a}\n" for c, a in PAIRS))
    table = load_springback_csv(path)
    assert math.degrees(table.command_for(math.radians(82))) == pytest.approx(90.0)


def test_default_table_covers_each_paper_radius_up_to_alpha_max():
    for radius in (0.0005, 0.001, 0.002):
        table = load_springback_csv(DEFAULT_TABLE, radius)
        command = table.command_for(math.radians(120))
        assert math.radians(120) < command < math.radians(180)
    with pytest.raises(FabricationError, match="no rows for wire radius 0.7 mm"):
        load_springback_csv(DEFAULT_TABLE, 0.0007)


def test_machine_without_table_or_matching_radius_gets_no_compensation():
    assert machine_springback(Machine(0.007, 2.0, wire_radius=0.0007)) is None
    own = machine_springback(Machine(0.007, 2.0, wire_radius=0.0007, springback_table=PAIRS))
    assert own is not None and own.achieved_for(math.radians(90)) == pytest.approx(
        math.radians(82))
