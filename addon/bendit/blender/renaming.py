"""Renaming a rod, marker or cable (a double-click in the sidebar lists, or a script): what
refers to it by name follows, so poses keep their targets and tensions, and cables, markers,
joints and template pins stay on their rods.

Each item keeps the name it had (``previous_name``) to know what to rename from: an item from a
file saved before it was kept renames alone, and :func:`~.scene_to_spec.scene_to_spec` names the
references it left dangling. The stored design result keeps the names it was designed with.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from . import joints, results, selection

Follow = Callable[[Any, str, str], None]


def renamed(item: Any, collection: str, follow: Follow) -> None:
    """``item`` of ``settings.<collection>`` has a new name: an empty one goes back to the old, one
    another item has gets a number (a reference must name one item), and the references follow."""
    old, new = item.previous_name, item.name
    if new == old:
        return
    if not new.strip() and old:
        item.name = old  # fires this again, with nothing to do
        return
    settings = item.id_data.bendit
    unique = selection.unique_name(new, [i for i in getattr(settings, collection) if i != item])
    if unique != new:
        item.name = unique  # fires this again, with the unique name
        return
    if old:
        follow(settings, old, new)
    item.previous_name = new


def follow_rod(settings: Any, old: str, new: str) -> None:
    on_rods = [*settings.markers, *settings.cables, *(g for c in settings.cables for g in c.guides),
               *settings.template_pins]
    for item in on_rods:
        if item.rod == old:
            item.rod = new
    for joint in settings.joints:
        joint.rod_a = new if joint.rod_a == old else joint.rod_a
        joint.rod_b = new if joint.rod_b == old else joint.rod_b
        joint.name = joints.label(joint)
    for template in settings.templates:
        if template.rod == old:
            template.rod = new
            template.name = results.template_label(new, template.type, template.s_start, template.s_end)


def follow_marker(settings: Any, old: str, new: str) -> None:
    for pose in settings.poses:
        if (target := pose.targets.get(old)) is not None:
            target.name = new


def follow_cable(settings: Any, old: str, new: str) -> None:
    for pose in settings.poses:
        if (tension := pose.tensions.get(old)) is not None:
            tension.name = new
