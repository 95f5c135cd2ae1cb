"""Point masses: empties with ``bendit.mass`` > 0, attached to the nearest rod point."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import bpy


def add_mass(scene: Any, location: Sequence[float], mass: float,
             name: str = "mass") -> bpy.types.Object:
    """Create a sphere empty at ``location`` (scene units) carrying ``mass`` kilograms."""
    if mass <= 0.0:
        raise ValueError("A mass must be positive (kg)")
    ob = bpy.data.objects.new(name, None)
    ob.empty_display_type = "SPHERE"
    ob.empty_display_size = 0.005 / scene.unit_settings.scale_length
    ob.location = location
    ob.bendit.mass = mass
    scene.collection.objects.link(ob)
    return ob


def mass_objects(scene: Any) -> list[bpy.types.Object]:
    return [ob for ob in scene.objects if ob.type == "EMPTY" and ob.bendit.mass > 0.0]
