"""Templates placed on a curved stretch are scaled by chord / l (rest_shape): checked against the
machine's limits divided by that factor, every instance keeps the real bend, straight and height
limits once placed."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from bendit.core.rest_shape import Slot, TemplatedShape, chord_scale, placed_limits
from bendit.fabrication.errors import FabricationError
from bendit.fabrication.polyline_bends import check_fabricable
from bendit.templates import get_template
from bendit.templates.database import _grid

MACHINE = {"template_length": 0.02, "h_max": 0.04, "d_min": 0.007, "alpha_max_deg": 120.0,
           "wire_radius": 0.0005}
RADIUS = 0.025  # of the circular rod: the template's 20 mm stretch turns by 0.8 rad


def _arc_rod() -> np.ndarray:
    phi = np.linspace(0.0, 0.06 / RADIUS, 2401)
    return np.c_[RADIUS * np.sin(phi), RADIUS * (1 - np.cos(phi)), np.zeros_like(phi)]


def test_chord_scale_of_a_circular_stretch():
    length = MACHINE["template_length"]
    exact = 2 * RADIUS * math.sin(length / (2 * RADIUS)) / length
    assert chord_scale(_arc_rod(), 0.02, length) == pytest.approx(exact, rel=1e-6)
    assert chord_scale(np.array([[0.0, 0, 0], [0.1, 0, 0]]), 0.03, length) == pytest.approx(1.0)


def _placed_is_fabricable(name: str, values: dict[str, float]) -> bool:
    template, length = get_template(name), MACHINE["template_length"]
    names = list(values)
    slot = Slot(rod=0, a=0.02, length=length, template=name, vertices=template.vertices, names=names,
                bounds=[(v, v) for v in values.values()])
    shape = TemplatedShape([_arc_rod()], [slot], 0.002, np.array(list(values.values())))
    first, last = shape.slot_nodes(0)
    placed = shape.rods(np.array(list(values.values())))[0][first:last + 1]
    u = (placed[-1] - placed[0]) / np.linalg.norm(placed[-1] - placed[0])  # the wire beyond, as checked
    off_chord = placed - placed[0] - np.outer((placed - placed[0]) @ u, u)
    if np.linalg.norm(off_chord, axis=1).max() > MACHINE["h_max"] + 1e-12:
        return False
    ends = np.array([placed[0] - MACHINE["d_min"] * u, *placed, placed[-1] + MACHINE["d_min"] * u])
    try:
        check_fabricable(ends, math.radians(MACHINE["alpha_max_deg"]), MACHINE["d_min"])
    except FabricationError:
        return False
    return True


@pytest.mark.parametrize("name", ["T3", "T7"])
def test_instances_meeting_the_scaled_limits_stay_fabricable_once_placed(name):
    template = get_template(name)
    limits = placed_limits(MACHINE, chord_scale(_arc_rod(), 0.02, MACHINE["template_length"]))
    assert limits["d_min"] > MACHINE["d_min"]
    nominal_only = 0
    for values in _grid(template, MACHINE, [p.levels for p in template.params]):
        if template.is_fabricable(values, limits):
            assert _placed_is_fabricable(name, values), values
        elif template.is_fabricable(values, MACHINE) and not _placed_is_fabricable(name, values):
            nominal_only += 1  # what the nominal check let through and placing broke
    assert nominal_only > 0, "the arc no longer tells the two checks apart"


def test_final_check_judges_a_template_at_its_placing_scale():
    """A T7 taller than h_max before placing, h_max or less once placed at scale 0.9: the final
    check must pass it (and fail it on a straight stretch)."""
    from bendit.core.design_result import template_problems
    from bendit.core.template_stages import SlotResult

    t7 = get_template("T7")
    limits = placed_limits(MACHINE, 0.9)
    tall = next(v for v in _grid(t7, limits, [p.levels for p in t7.params])
                if t7.is_fabricable(v, limits) and max(abs(v["h1"]), abs(v["h2"])) > MACHINE["h_max"])
    spec = {"machine": {k: v for k, v in MACHINE.items() if k != "wire_radius"},
            "material": {"radius": MACHINE["wire_radius"]}}  # what template_machine reads

    def slot(scale: float) -> SlotResult:
        return SlotResult(rod="arm", s_start=0.2, s_end=0.4, template="T7", values={**tall, "theta": 0.0},
                          scale=scale)
    assert template_problems(spec, [slot(0.9)]) == []
    assert any("h_max" in p or "bounds" in p for p in template_problems(spec, [slot(1.0)]))


def test_a_location_inside_a_template_maps_to_its_nearest_point_and_chord_fraction():
    template, length = get_template("T3"), MACHINE["template_length"]
    values = template.initial_values(MACHINE)
    names = list(template.tunable_names)
    held = {k: v for k, v in values.items() if k not in names}
    slot = Slot(rod=0, a=0.02, length=length, template="T3", vertices=template.vertices, names=names,
                held=held, bounds=[(values[n], values[n]) for n in names])
    shape = TemplatedShape([_arc_rod()], [slot], 0.002, np.array([values[n] for n in names]))
    first, last = shape.slot_nodes(0)
    total = shape.arc[0][-1]
    assert shape.chord(0, 0.025 / total) == (first, last, pytest.approx(0.25))  # 5 mm into 20 mm
    assert shape.chord(0, 0.01 / total) is None and shape.chord(0, 0.05 / total) is None
    # A guide there takes the template point nearest to it along the chord, not the template's
    # start (up to l/2 away: that shifted the cable's pull).
    node = shape.locate(0, 0.025 / total)
    along = shape.fractions[0]
    assert first < node < last and node - first == int(np.argmin(np.abs(along - 0.25)))
    assert abs(along[node - first] - 0.25) <= 0.5 * np.max(np.diff(along))


def test_guides_moved_onto_one_template_point_leave_the_wire_solvable():
    # Two guides of one cable 0.4 mm apart, 7 mm into a 20 mm template, take one template point.
    from bendit import _native
    from bendit.core.design_setup import DESIGN_ITERATIONS, DESIGN_TOLERANCE, design_poses
    from bendit.core.equilibrium import NEWTON
    from bendit.core.model_build import build_model
    from bendit.core.template_stages import templated_model
    from bendit.spec.defaults import normalize_spec
    from design_cases import CANTILEVER

    spec = copy.deepcopy(CANTILEVER)
    spec["cables"][0]["guides"] = [{"rod": "beam", "s": s, "offset": [0, 0, -0.004]} for s in (0.37, 0.374)]
    built0 = build_model(normalize_spec(spec))
    template = get_template("T0")
    slot = Slot(rod=0, a=0.03, length=built0.spec["machine"]["template_length"], template="T0",
                vertices=template.simulation_polyline, names=[], held={"theta": 0.0})
    built, shape = templated_model(built0, [slot], np.zeros(0))
    guides = {built.global_node("beam", g["s"]) for g in spec["cables"][0]["guides"]}
    first, last = shape.slot_nodes(0)
    assert len(guides) == 1 and built.model.rod_nodes(0)[first] < guides.pop() < built.model.rod_nodes(0)[last]
    solver = _native.StaticSolver(built.model)
    for pose in design_poses(built, [{"flexor": 1.0}] * len(spec["poses"]), None):
        report = solver.solve(pose.base, built.model.rest_state(), DESIGN_ITERATIONS, DESIGN_TOLERANCE,
                              **NEWTON)
        assert report.converged and report.stable, report.message


def test_slots_meeting_a_hair_apart_at_a_corner_share_their_end_point():
    # A knee 39.99998 mm along a rounded bone chain: the first piece's two templates end at 40 mm,
    # the next piece's start at the corner node.
    knee = 0.03999998
    rod = np.array([[0.0, 0.0, 0.0], [knee, 0.0, 0.0], [knee + 0.04 * math.cos(1.1), -0.04 * math.sin(1.1), 0.0]])
    fine = np.vstack([np.linspace(rod[0], rod[1], 17)[:-1], np.linspace(rod[1], rod[2], 17)])
    t0 = get_template("T0")
    slots = [Slot(rod=0, a=a, length=0.02, template="T0", vertices=t0.simulation_polyline, names=[],
                  held={"theta": 0.0}) for a in (0.0, 0.02, knee, knee + 0.02)]
    shape = TemplatedShape([fine], slots, 0.0025, np.zeros(0))
    (points,) = shape.rods(np.zeros(0))
    edges = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert edges.min() > 1e-4
    assert shape.slot_nodes(1)[1] == shape.slot_nodes(2)[0]
