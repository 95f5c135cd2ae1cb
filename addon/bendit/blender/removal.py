"""Taking back what was added: a rod, a marker, a pose, a cable's guide (cables: remove_cable).

Each checks its argument before the scene changes and removes what would dangle without the
item (a rod's markers and joints, a marker's targets in every pose).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from . import arguments, selection
from .cables import cables_on
from .markers import drop_marker


def remove_rod(scene: Any, name: str) -> None:
    """Remove a rod with its markers (and their targets), its joints and its template pins, and
    the stored design result if it has the rod (exports and Use Alternative would read it; the
    result's objects stay in the scene until the next Design). A rod some cable is attached to or
    guided along is refused: remove or move the cable first."""
    scene = selection.scene_or_context(scene)
    settings = scene.bendit
    index = settings.rods.find(arguments.name("name", name))
    if index < 0:
        raise ValueError(f"No rod named {name}")
    users = cables_on(settings, name)
    if users:
        raise ValueError(f"Rod {name} carries cable {', '.join(users)}: remove the cable or move "
                         "its points to another rod first")
    for marker in [m.name for m in settings.markers if m.rod == name]:
        remove_marker(scene, marker)
    _remove_where(settings.joints, lambda j: name in (j.rod_a, j.rod_b))
    _remove_where(settings.template_pins, lambda p: p.rod == name)
    if name in _result_rods(settings.result_json):  # exports and Use Alternative read it: it is stale
        settings.result_json = ""
        settings.templates.clear()
    settings.template_index = max(0, min(settings.template_index, len(settings.templates) - 1))
    settings.rods.remove(index)
    settings.rod_index = min(settings.rod_index, len(settings.rods) - 1)


def remove_marker(scene: Any, name: str) -> None:
    """Remove a marker and its target in every pose."""
    _remove_named(scene, "markers", "marker_index", "marker", name, drop_marker)


def remove_pose(scene: Any, name: str) -> None:
    """Remove a pose (its targets and tensions with it)."""
    _remove_named(scene, "poses", "pose_index", "pose", name)


def _remove_named(scene: Any, items: str, index: str, what: str, name: str,
                  remove: Callable[[Any, int], None] | None = None) -> None:
    """Remove item ``name`` of ``settings.<items>`` (by ``remove(settings, i)`` if given, to take
    what refers to it too), keeping ``settings.<index>`` in range."""
    settings = selection.scene_or_context(scene).bendit
    collection = getattr(settings, items)
    found = collection.find(arguments.name("name", name))
    if found < 0:
        raise ValueError(f"No {what} named {name}")
    if remove is None:
        collection.remove(found)
    else:
        remove(settings, found)
    setattr(settings, index, min(getattr(settings, index), len(collection) - 1))


def remove_guide(scene: Any, cable: str, index: int) -> None:
    """Remove guide ``index`` (from the anchor side, from 0) of a cable."""
    scene = selection.scene_or_context(scene)
    settings = scene.bendit
    if arguments.name("cable", cable) not in settings.cables:
        raise ValueError(f"No cable named {cable}")
    guides = settings.cables[cable].guides
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(guides):
        raise ValueError(f"index must be a guide of cable {cable}, from 0 to {len(guides) - 1}, got {index!r}")
    guides.remove(index)
    settings.cables[cable].guide_index = min(settings.cables[cable].guide_index, len(guides) - 1)


def _result_rods(result_json: str) -> set[str]:
    try:
        return {rod["name"] for rod in json.loads(result_json)["rods"]} if result_json else set()
    except (ValueError, KeyError, TypeError):
        return set()


def _remove_where(collection: Any, doomed: Callable[[Any], bool]) -> None:
    for i in reversed(range(len(collection))):
        if doomed(collection[i]):
            collection.remove(i)
