"""The frame rest wires are read at: the scene's start frame where an armature or curve may
move with the frame, so a spec does not depend on the frame shown."""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from typing import Any

from . import compat
from .evaluation import refresh, require_evaluated


def _animated(ob: Any, with_bones: bool) -> bool:
    """Whether an object has animation that plays: NLA strips (not looked into: at worst one
    needless frame change), or keyed or driven properties; those of its bones only count
    ``with_bones`` (a rig's pose does not move its own rest wire, but moves what hangs from
    it). Animation of its data counts too (a path's Evaluation Time moves what follows it)."""
    anim = ob.animation_data
    if _data_animated(ob.data):
        return True
    if anim is None:
        return False
    if any(len(track.strips) > 0 for track in anim.nla_tracks if not track.mute):
        return True
    paths = [fc.data_path for fc in compat.fcurves_of(ob)] + [d.data_path for d in anim.drivers]
    return any(with_bones or not path.startswith("pose.") for path in paths)


def _data_animated(data: Any) -> bool:
    anim = getattr(data, "animation_data", None)
    return anim is not None and (any(compat.fcurves_of(data)) or len(anim.drivers) > 0
                                 or any(len(t.strips) > 0 for t in anim.nla_tracks if not t.mute))


def _hangs_from(ob: Any) -> Iterator[tuple[Any, str]]:
    """``(object, bone or "")`` an object's world transform is taken from: its parent and the
    targets of its constraints."""
    if ob.parent is not None:
        yield ob.parent, ob.parent_bone if ob.parent_type == "BONE" else ""
    for constraint in ob.constraints:
        if constraint.mute:
            continue
        if getattr(constraint, "target", None) is not None:
            yield constraint.target, getattr(constraint, "subtarget", "")
        for target in getattr(constraint, "targets", ()):  # the Armature constraint
            if target.target is not None:
                yield target.target, target.subtarget


def _moves(ob: Any, seen: frozenset[str] = frozenset()) -> bool:
    """Whether an object's world transform can change with the frame: it is animated, or it
    hangs from something that moves (through a bone: that rig's pose animation, or any bone
    constraint, counts too). Unsure cases count as moving: the cost is a frame change."""
    if ob.name in seen:
        return False
    if _animated(ob, with_bones=False):
        return True
    seen = seen | {ob.name}
    return any(_moves(other, seen) or (bone != "" and _pose_moves(other))
               for other, bone in _hangs_from(ob))


def _pose_moves(ob: Any) -> bool:
    return _animated(ob, with_bones=True) or (
        ob.pose is not None and any(len(pb.constraints) > 0 for pb in ob.pose.bones))


@contextlib.contextmanager
def rest_frame(scene: Any, objects: Iterable[Any]) -> Iterator[None]:
    """The scene at its start frame while rest wires (and what hangs on them: masses, anchors)
    are read, where one of ``objects`` may move with the frame (_moves, a curve's keyed points
    included), so the spec does not depend on the frame shown; the frame restored. World matrices
    are fresh either way. Changing frames re-evaluates animation, as scrubbing does: an unkeyed
    edit of a keyed property is lost. An object the scene does not evaluate is refused: its
    world matrix is whatever was last computed, not where a script may have moved it since."""
    refresh(scene)
    objects = [ob for ob in objects if ob is not None]
    for ob in objects:
        require_evaluated(scene, ob, "where it is")
    moving = [ob for ob in objects if _moves(ob)]  # a curve's keyed points: its data animated
    if not moving:
        yield
        return
    start = (scene.frame_current, scene.frame_subframe)
    scene.frame_set(scene.frame_start)
    try:
        yield
    finally:
        scene.frame_set(start[0], subframe=start[1])


def hung_from_bones(objects: Iterable[Any]) -> set[str]:
    """Names of the armatures whose bones these objects hang from (through parents and
    constraints, at any depth)."""
    found: set[str] = set()
    todo, seen = [ob for ob in objects if ob is not None], set()
    while todo:
        ob = todo.pop()
        if ob.name in seen:
            continue
        seen.add(ob.name)
        for other, bone in _hangs_from(ob):
            if bone and other.type == "ARMATURE":
                found.add(other.name)
            todo.append(other)
    return found


@contextlib.contextmanager
def rest_pose(scene: Any, rigs: Iterable[Any]) -> Iterator[None]:
    """The wires' rigs in their rest position while what hangs from their bones (masses, anchors)
    is read: a rig's wire is its rest pose, so a weight parented to the foot bone belongs where the
    foot's rest bone holds it, not where the start frame's pose does. Restored after; a rig whose
    armature cannot be changed (linked from a library) is read as posed."""
    changed = []
    for data in {rig.data.name: rig.data for rig in rigs if rig is not None}.values():
        if data.pose_position != "REST" and not data.is_editmode and data.library is None:
            data.pose_position = "REST"
            changed.append(data)
    if changed:
        refresh(scene)
    try:
        yield
    finally:
        for data in changed:
            data.pose_position = "POSE"
        if changed:
            refresh(scene)
