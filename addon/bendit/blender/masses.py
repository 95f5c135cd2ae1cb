"""Point masses: empties with ``bendit.mass`` > 0, attached to the nearest rod point."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import bpy

from . import arguments, selection


def add_mass(scene: Any, location: Sequence[float], mass: float,
             name: str = "mass") -> bpy.types.Object:
    """Create a sphere empty at ``location`` (scene units) carrying ``mass`` kilograms."""
    scene = selection.scene_or_context(scene)
    name = arguments.name("name", name)
    mass = arguments.number("mass", mass)
    point = arguments.vector3("location", location, " (scene units)")
    if not 0.0 < mass < math.inf:
        raise ValueError(f"A mass must be a finite number > 0 (kg), got {mass}")
    ob = bpy.data.objects.new(name, None)
    ob.empty_display_type = "SPHERE"
    ob.empty_display_size = 0.005 / scene.unit_settings.scale_length
    ob.location = point
    ob.bendit.mass = mass
    scene.collection.objects.link(ob)
    return ob


def mass_objects(scene: Any) -> list[bpy.types.Object]:
    return [ob for ob in scene.objects if ob.type == "EMPTY" and ob.bendit.mass > 0.0]
