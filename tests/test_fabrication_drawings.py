"""1:1 SVG drawings: real millimetres, one wire path as long as the wire, numbered bends."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from bendit.fabrication.machine import Machine
from bendit.fabrication.program import bend_program
from bendit.fabrication.svg_drawing import overview_svg, piece_svg
from emulators.results import SPATIAL, ZIGZAG, sampled


def polyline_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


NS = {"svg": "http://www.w3.org/2000/svg"}
MACHINE = Machine(d_min=0.007, alpha_max=math.radians(120), wire_radius=0.0005)


def _path_points(d: str) -> np.ndarray:
    numbers = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", d)]
    return np.array(numbers).reshape(-1, 2)


def _path_length_mm(d: str) -> float:
    return float(np.linalg.norm(np.diff(_path_points(d), axis=0), axis=1).sum())


def _program(name, corners):
    return bend_program({"name": name, "rest_points": sampled(corners)}, 0, MACHINE)


def test_piece_svg_is_true_size_and_its_path_is_the_wire_length():
    program = _program("zig", ZIGZAG)
    root = ET.fromstring(piece_svg(program, 1.0))
    width, height = root.get("width"), root.get("height")
    assert width.endswith("mm") and height.endswith("mm")
    assert root.get("viewBox").split() == ["0", "0", width[:-2], height[:-2]]
    wire = root.find("svg:path[@id='wire']", NS)
    assert wire.get("stroke-width") == "1"  # the wire's diameter
    assert _path_length_mm(wire.get("d")) == pytest.approx(
        polyline_length(np.array(ZIGZAG)) * 1e3, abs=0.1)
    bar = root.find("svg:path[@id='scale-bar']", NS).get("d")
    assert _path_length_mm(bar) == pytest.approx(10.0)
    labels = [t.text for t in root.findall("svg:text", NS)]
    assert {"1", "2", "3", "10 mm"} <= set(labels)


def test_drawing_keeps_the_shape_up_to_a_rigid_motion():
    root = ET.fromstring(piece_svg(_program("zig", ZIGZAG), 1.0))
    xy = _path_points(root.find("svg:path[@id='wire']", NS).get("d"))
    corners = np.array(ZIGZAG)[:, :2] * 1e3
    for i in range(len(corners)):
        for j in range(i + 1, len(corners)):
            assert np.linalg.norm(xy[i] - xy[j]) == pytest.approx(
                np.linalg.norm(corners[i] - corners[j]), abs=1e-3)


def test_overview_holds_every_piece_side_by_side():
    programs = [_program("zig", ZIGZAG), _program("twist", SPATIAL)]
    root = ET.fromstring(overview_svg(programs, 1.0))
    paths = {g.get("id"): g.find("svg:path", NS) for g in root.findall("svg:g", NS)}
    assert set(paths) == {"piece-zig", "piece-twist"}
    first, second = (_path_points(paths[k].get("d")) for k in ("piece-zig", "piece-twist"))
    assert first[:, 0].max() < second[:, 0].min()  # no overlap
    assert _path_length_mm(paths["piece-zig"].get("d")) == pytest.approx(
        polyline_length(np.array(ZIGZAG)) * 1e3, abs=0.1)
    texts = " ".join(t.text for t in root.iter("{http://www.w3.org/2000/svg}text"))
    assert "twist (spatial: projection)" in texts
