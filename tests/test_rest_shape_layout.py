"""Which original nodes a templated rod keeps: those farther than the clearance from every slot,
and every corner of the rest shape outside the slots (a bone chain's joint a few millimetres
past a template stays where it is, and so do the marker and the wire beyond it)."""

from __future__ import annotations

import numpy as np
from bendit.core.rest_shape import Slot, TemplatedShape
from bendit.templates import get_template

MACHINE = {"template_length": 0.02, "h_max": 0.04, "d_min": 0.007, "alpha_max_deg": 120.0,
           "wire_radius": 0.0005}
CORNER = 0.026  # arc length of the bone chain's one joint: 6 mm past the slot's end


def _bone_chain() -> np.ndarray:
    """Two straight bones, 2 mm nodes, turning by 30 degrees at CORNER (a node)."""
    first = np.c_[np.arange(0.0, CORNER + 1e-9, 0.002), np.zeros(14), np.zeros(14)]
    turn = np.array([np.cos(np.radians(30)), np.sin(np.radians(30)), 0.0])
    second = first[-1] + np.outer(np.arange(0.002, 0.0301, 0.002), turn)
    return np.vstack([first, second])


def _shape(rod: np.ndarray) -> TemplatedShape:
    tg = get_template("TG")
    names = [*tg.param_names, "theta"]
    box = {**tg.bounds(MACHINE), "theta": (-np.pi, np.pi)}
    slot = Slot(rod=0, a=0.0, length=MACHINE["template_length"], template="TG", vertices=tg.vertices,
                names=names, bounds=[box[n] for n in names])
    values = tg.initial_values(MACHINE)
    initial = np.array([values[n] for n in tg.param_names] + [0.0])
    return TemplatedShape([rod], [slot], 0.002, initial, clearance=MACHINE["d_min"])


def test_a_corner_within_the_clearance_is_kept_and_straight_nodes_there_are_not():
    rod = _bone_chain()
    shape = _shape(rod)
    corner = int(np.argmin(np.abs(shape.arc[0] - CORNER)))
    kept = shape.kept[0]
    assert corner in kept
    # The straight nodes between the slot's end (20 mm) and 20 + d_min go, as before.
    arcs = shape.arc[0]
    assert not [j for j in kept if 0.02 < arcs[j] < 0.02 + MACHINE["d_min"] and j != corner]
    # Beyond the slot the templated rod is the rest shape itself, joint included.
    placed = shape.rods(np.array([0.003, 0.0, 0.0, 0.0]))[0]
    first_after = shape.slot_nodes(0)[1] + 1
    assert np.allclose(placed[first_after:], rod[corner:], atol=1e-15)


def test_a_marker_on_the_corner_stays_on_it():
    rod = _bone_chain()
    shape = _shape(rod)
    placed = shape.rods(np.array([0.003, 0.0, 0.0, 0.0]))[0]
    node = shape.locate(0, CORNER / shape.arc[0][-1])
    assert np.allclose(placed[node], rod[int(np.argmin(np.abs(shape.arc[0] - CORNER)))], atol=1e-15)


def test_a_marker_on_a_dropped_straight_node_stays_where_it_was():
    rod = _bone_chain()
    shape = _shape(rod)
    placed = shape.rods(np.array([0.003, 0.0, 0.0, 0.0]))[0]
    arcs = shape.arc[0]
    dropped = int(np.argmin(np.abs(arcs - 0.022)))  # 2 mm past the slot's end, within d_min
    assert dropped not in shape.kept[0]
    first, last, w = shape.chord(0, arcs[dropped] / arcs[-1] + 1e-4)  # nearest is still that node
    assert np.allclose((1 - w) * placed[first] + w * placed[last], rod[dropped], atol=1e-15)
    # On a kept node there is no chord: the marker is that node.
    assert shape.chord(0, CORNER / arcs[-1]) is None
