"""1:1 reference drawings (SVG, millimetres) to compare bent pieces against (method.md §6).

A piece's drawing has ``width``/``height`` in mm and a viewBox in mm, so it prints at true
size. The wire is one polyline path (``id="wire"``) stroked at the wire's diameter, each bend
carries its number from the bend program, coils are labelled on their chord, and a 10 mm
scale bar (``id="scale-bar"``) lets a print be checked with a ruler. The overview sheet lays
all pieces side by side at the same scale; a spatial piece appears there as its projection
onto its best-fit plane (and gets no drawing of its own).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np

from .geometry import Points, plane_basis
from .program import BendProgram

MARGIN_MM = 10.0
SCALE_BAR_MM = 10.0
LABEL_MM = 3.0  # font size
GAP_MM = 15.0  # between pieces on the overview sheet
SVG_NS = "http://www.w3.org/2000/svg"


def _plane_coordinates(points: Points) -> np.ndarray:
    """(n, 2) mm coordinates in the piece's plane, x along the first edge, SVG y downwards."""
    _, normal, _ = plane_basis(points)
    first = points[1] - points[0]
    e1 = first - (first @ normal) * normal
    if np.linalg.norm(e1) < 1e-12:
        e1 = plane_basis(points)[0][0]
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    relative = points - points[0]
    return np.column_stack([relative @ e1, -(relative @ e2)]) * 1e3


def _text(parent: ET.Element, x: float, y: float, text: str, size: float = LABEL_MM) -> None:
    element = ET.SubElement(parent, "text", x=f"{x:.3f}", y=f"{y:.3f}",
                            attrib={"font-size": f"{size:g}", "font-family": "sans-serif"})
    element.text = text


def _piece(parent: ET.Element, program: BendProgram, wire_diameter_mm: float,
           xy: np.ndarray, wire_id: str) -> None:
    """Wire path, bend numbers and coil labels of one piece, in the given coordinates."""
    path = "M " + " L ".join(f"{x:.4f} {y:.4f}" for x, y in xy)
    ET.SubElement(parent, "path", id=wire_id,
                  d=path, fill="none", stroke="black",
                  attrib={"stroke-width": f"{wire_diameter_mm:g}", "stroke-linejoin": "round",
                          "class": "wire"})
    vertex = 0
    bend_number = 0
    for step in program.steps:
        if step.kind == "coil":
            middle = 0.5 * (xy[vertex] + xy[vertex + 1])
            _text(parent, middle[0], middle[1] - 2.0, "coil")
            continue
        vertex += 1
        if step.kind != "bend" or step.angle == 0.0:
            continue
        bend_number += 1
        inward = (xy[vertex - 1] - xy[vertex]) / np.linalg.norm(xy[vertex - 1] - xy[vertex])
        if vertex + 1 < len(xy):
            ahead = xy[vertex + 1] - xy[vertex]
            inward = inward + ahead / np.linalg.norm(ahead)
        outward = -inward / np.linalg.norm(inward) if np.linalg.norm(inward) > 1e-9 else inward
        label = xy[vertex] + 2.5 * outward
        _text(parent, label[0] - 1.0, label[1] + 1.0, str(bend_number))


def _scale_bar(parent: ET.Element, x: float, y: float) -> None:
    ET.SubElement(parent, "path", id="scale-bar", d=f"M {x:g} {y:g} L {x + SCALE_BAR_MM:g} {y:g}",
                  stroke="black", attrib={"stroke-width": "0.3"})
    _text(parent, x + SCALE_BAR_MM + 2.0, y + 1.0, f"{SCALE_BAR_MM:g} mm")


def _sheet(width: float, height: float) -> ET.Element:
    return ET.Element("svg", xmlns=SVG_NS, width=f"{width:.3f}mm", height=f"{height:.3f}mm",
                      viewBox=f"0 0 {width:.3f} {height:.3f}")


# Characters XML 1.0 forbids (ElementTree writes them as they are): a rod name may hold them.
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def _serialise(root: ET.Element) -> str:
    ET.indent(root)
    return _NOT_XML.sub("\ufffd", ET.tostring(root, encoding="unicode", xml_declaration=True)) + "\n"


def piece_svg(program: BendProgram, wire_diameter_mm: float) -> str:
    """1:1 drawing of one planar piece."""
    xy = _plane_coordinates(program.points)
    low, high = xy.min(axis=0), xy.max(axis=0)
    xy = xy - low + MARGIN_MM
    size = high - low
    width = size[0] + 2 * MARGIN_MM
    height = size[1] + 2 * MARGIN_MM + 2 * LABEL_MM
    root = _sheet(width, height)
    _text(root, MARGIN_MM, LABEL_MM + 1.0, f"{program.rod}: 1:1, units mm")
    _piece(root, program, wire_diameter_mm, xy, "wire")
    _scale_bar(root, MARGIN_MM, height - MARGIN_MM / 2)
    return _serialise(root)


def overview_svg(programs: list[BendProgram], wire_diameter_mm: float) -> str:
    """All pieces on one 1:1 sheet, left to right."""
    placed = []
    x = MARGIN_MM
    tallest = 0.0
    for program in programs:
        xy = _plane_coordinates(program.points)
        xy = xy - xy.min(axis=0)
        placed.append((program, xy + [x, MARGIN_MM + 2 * LABEL_MM]))
        x += xy[:, 0].max() + GAP_MM
        tallest = max(tallest, xy[:, 1].max())
    width = x - GAP_MM + MARGIN_MM
    height = tallest + 2 * MARGIN_MM + 4 * LABEL_MM
    root = _sheet(max(width, 2 * MARGIN_MM + 3 * SCALE_BAR_MM), height)
    for program, xy in placed:
        group = ET.SubElement(root, "g", id=f"piece-{program.rod}")
        kind = "" if program.planar else " (spatial: projection)"
        _text(group, xy[:, 0].min(), MARGIN_MM + LABEL_MM, f"{program.rod}{kind}")
        _piece(group, program, wire_diameter_mm, xy, f"wire-{program.rod}")
    _scale_bar(root, MARGIN_MM, height - MARGIN_MM / 2)
    return _serialise(root)
