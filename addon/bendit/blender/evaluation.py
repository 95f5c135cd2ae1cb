"""Where the scene's evaluated state comes from: fresh world matrices, the scene's own
depsgraph, and the check that an object is evaluated at all (one disabled in viewports, or in
a collection excluded from the view layer, keeps whatever transform was last computed)."""

from __future__ import annotations

from typing import Any

import bpy


def refresh(scene: Any) -> None:
    """Recompute world matrices: a script may have moved objects since the last update."""
    for view_layer in scene.view_layers:
        view_layer.update()


def _view_layer(scene: Any) -> Any:
    """The view layer ``scene_depsgraph`` evaluates."""
    return bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0]


def scene_depsgraph(scene: Any) -> Any:
    """The evaluated depsgraph of ``scene``: the window's view layer for the context scene, else
    its first view layer (``frame_set`` evaluates every view layer of the scene it is called on)."""
    if bpy.context.scene == scene:
        return bpy.context.evaluated_depsgraph_get()
    return scene.view_layers[0].depsgraph


def evaluated(scene: Any, ob: Any) -> bool:
    """Whether ``scene`` evaluates ``ob`` (require_evaluated, without the error)."""
    try:
        require_evaluated(scene, ob, "")
    except ValueError:
        return False
    return True


def require_evaluated(scene: Any, ob: Any, what: str) -> None:
    """Raise ValueError unless ``scene`` evaluates ``ob`` with its animation: one disabled in
    viewports (itself or every collection it is in) or outside the view layer (an excluded
    collection) would give the rest pose, or a stale frame when another object depends on it,
    silently. Call it after ``refresh``: a visibility changed since is not in the depsgraph yet."""
    if scene.objects.get(ob.name) != ob:
        raise ValueError(f"{ob.name} is not in scene {scene.name} (unlinked since), so {what} cannot be "
                         f"read: link it to the scene again")
    enabled = (ob.name in _view_layer(scene).objects and not ob.hide_viewport
               and any(not c.hide_viewport for c in ob.users_collection))
    if not (enabled and ob.evaluated_get(scene_depsgraph(scene)).is_evaluated):
        raise ValueError(f"{ob.name} is not evaluated in scene {scene.name} (disabled in viewports, or its "
                         f"collection is excluded from the view layer), so {what} cannot be read: enable it")
