"""Bone chains: rest polylines for rods, and posed tails for targets."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import bpy
from mathutils import Vector

from . import compat, polyline, selection, units

# A child's head this close to its parent's tail (relative to the parent's length) is at it.
_SAME_POINT = 1e-6
# Chain ends closer than this (metres) meet in one joint; the spec allows 1e-6 m.
JOINT_TOLERANCE_M = 5e-7


_CHANNELS = ("location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale")
_TRANSFORMS = {f"{prefix}{channel}" for prefix in ("", "delta_") for channel in _CHANNELS}


def _moves(ob: Any) -> bool:
    """Whether an object's world transform changes with the frame: keyed or driven transform
    channels on it or on a parent (its bones' animation does not move the rest pose)."""
    while ob is not None:
        anim = ob.animation_data
        if anim is not None and (any(fc.data_path in _TRANSFORMS for fc in compat.fcurves_of(ob))
                                 or any(d.data_path in _TRANSFORMS for d in anim.drivers)):
            return True
        ob = ob.parent
    return False


def _points_keyed(ob: Any) -> bool:
    """Whether a curve's own points are keyed or driven: animation writes them into the spline
    data a rod is read from (an armature's rest bones never change with the frame)."""
    anim = ob.data.animation_data if ob.type == "CURVE" else None
    return anim is not None and (any(compat.fcurves_of(ob.data)) or len(anim.drivers) > 0)


@contextlib.contextmanager
def rest_frame(scene: Any, objects: Iterable[Any]) -> Iterator[None]:
    """The scene at its start frame while rest wires are read, where an armature or curve object
    moves with the frame (or a curve's points are keyed), so the spec does not depend on the
    frame shown; the frame restored."""
    if not any(ob is not None and (_moves(ob) or _points_keyed(ob)) for ob in objects):
        yield
        return
    start = (scene.frame_current, scene.frame_subframe)
    scene.frame_set(scene.frame_start)
    try:
        yield
    finally:
        scene.frame_set(start[0], subframe=start[1])


def _continues(armature: bpy.types.Object, parent: Any, child: Any) -> bool:
    """Whether a child bone goes on from its parent's tail along one wire: its head at the
    tail, or across a gap the wire bridges without turning back (the bridge heads on from the
    parent, and the child on from the bridge). A child whose head sits at its parent's head,
    or a hair behind the tail, would fold the wire onto itself: it starts a rod of its own."""
    mw = armature.matrix_world
    head, tail = mw @ parent.head_local, mw @ parent.tail_local
    gap = mw @ child.head_local - tail
    if gap.length <= _SAME_POINT * (tail - head).length:
        return True
    return gap.dot(tail - head) > 0 and (mw @ child.tail_local - mw @ child.head_local).dot(gap) > 0


def deform_bones(armature: bpy.types.Object) -> list[str]:
    """The bones a whole armature's wire is made of: its deforming ones (IK targets, poles and
    other control bones are not part of the character), or all of them if none deforms."""
    deform = [b.name for b in armature.data.bones if b.use_deform]
    return deform or [b.name for b in armature.data.bones]


def chains(armature: bpy.types.Object, bone_names: Iterable[str] | None = None) -> list[list[str]]:
    """Split bones into root-to-tip chains: a chain follows a bone's only chosen child where
    that child goes on from it (_continues).

    ``bone_names`` defaults to every bone. A bone with several chosen children ends its chain
    and each child starts a new one, so a branching rig gives one rod per branch.
    """
    bones = armature.data.bones
    chosen = set(bone_names) if bone_names is not None else {b.name for b in bones}
    unknown = chosen - {b.name for b in bones}
    if unknown:
        raise ValueError(f"{armature.name} has no bone named {', '.join(sorted(unknown))}")

    def kids(name: str) -> list[str]:
        return [c.name for c in bones[name].children if c.name in chosen]

    def next_bone(name: str) -> str | None:
        only = kids(name)
        return only[0] if len(only) == 1 and _continues(armature, bones[name], bones[only[0]]) else None

    starts = [b.name for b in bones if b.name in chosen
              and (b.parent is None or b.parent.name not in chosen or next_bone(b.parent.name) != b.name)]
    result = []
    for start in starts:
        chain = [start]
        while (following := next_bone(chain[-1])) is not None:
            chain.append(following)
        result.append(chain)
    return result


def encode_chain(chain: Sequence[str]) -> str:
    """A chain as stored on a rod (a JSON list: bone names may hold commas)."""
    return json.dumps(list(chain))


def decode_chain(text: str) -> list[str]:
    """A rod's stored chain; files saved before the JSON form hold the names joined by commas."""
    return json.loads(text) if text.startswith("[") else text.split(",")


def _chain_points(heads: Sequence[Vector], tails: Sequence[Vector]) -> tuple[list[Vector], list[int]]:
    """The polyline and the index of each bone's tail in it. A disconnected child adds its
    head, so the wire bridges the gap instead of skipping it."""
    points, tail_index = [heads[0]], []
    for head, tail in zip(heads, tails, strict=True):
        if len(points) > 1 and (head - points[-1]).length > _SAME_POINT * (points[-1] - points[-2]).length:
            points.append(head)
        points.append(tail)
        tail_index.append(len(points) - 1)
    return points, tail_index


def _rest(armature: bpy.types.Object, chain: Sequence[str]) -> tuple[list[Vector], list[int]]:
    mw = armature.matrix_world
    bones = [armature.data.bones[n] for n in chain]
    return _chain_points([mw @ b.head_local for b in bones], [mw @ b.tail_local for b in bones])


def rest_points(armature: bpy.types.Object, chain: Sequence[str]) -> list[Vector]:
    """World-space rest-pose polyline of a chain, in scene units."""
    return _rest(armature, chain)[0]


def rest_tail_fraction(armature: bpy.types.Object, chain: Sequence[str], bone: str) -> float:
    """Arc-length fraction ``s`` of a bone's tail along the chain's rest polyline (measured along
    the chain, so a chain that touches itself still gives the bone's own tail)."""
    points, tail_index = _rest(armature, chain)
    arc = polyline.cumulative_lengths([tuple(p) for p in points])
    return arc[tail_index[list(chain).index(bone)]] / arc[-1]


def posed_tail(armature_eval: bpy.types.Object, bone: str) -> Vector:
    """World-space tail of a posed bone of an *evaluated* armature (constraints, drivers)."""
    return armature_eval.matrix_world @ armature_eval.pose.bones[bone].tail


def _end_groups(ends: Sequence[tuple[str, str, Sequence[float]]]) -> list[list[int]]:
    """Indices of ``(rod, end, SI point)`` entries grouped by where they are (joint clusters)."""
    groups: list[list[int]] = []
    for i, (_, _, p) in enumerate(ends):
        home = next((g for g in groups if any(
            sum((a - b) ** 2 for a, b in zip(p, ends[j][2], strict=True)) <= JOINT_TOLERANCE_M ** 2
            for j in g)), None)
        if home is None:
            groups.append([i])
        else:
            home.append(i)
    return [g for g in groups if len(g) > 1]


def joints_between(ends: Sequence[tuple[str, str, Sequence[float]]]) -> list[tuple[int, int]]:
    """Joints ``(hub, other)`` among rod ends given as ``(rod, "START"|"END", SI point)``.

    Ends meeting at one point are joined to one hub each (a star, never a cycle): the tail of
    the chain the others branch from when there is one, else the first end listed.
    """
    joints = []
    for group in _end_groups(ends):
        hub = next((i for i in group if ends[i][1] == "END"), group[0])
        joints.extend((hub, i) for i in group if i != hub)
    return joints


def wire_from_bones(context_or_objects: Any, bones: Iterable[str] | None = None,
                    segment_length_mm: float = 2.0, support: str = "CLAMP",
                    markers: str = "TIP") -> list[str]:
    """Add one rod per bone chain of the given armatures; return the rod names.

    ``context_or_objects`` is a context (its selected armatures, and its selected pose bones
    when in pose mode) or armature objects (their deforming bones, deform_bones, unless
    ``bones`` is given).
    ``markers``: ``"TIP"`` puts a marker on the last tail of each chain, ``"JOINTS"`` on every
    bone tail, ``"NONE"`` adds none; each marker's targets come from its bone's tail.

    Chains that meet (a branch starting at its parent chain's tail, or chain ends at one
    point) become separate rods joined in ``scene.bendit.joints`` (spec ``joints``); a branch
    whose start is joined is held through its joint, so only root chains get ``support``.

    Run again on chains it made rods for, it refreshes those rods (segment length, support)
    and adds no twins: their markers, joints and the cables on them stay.
    """
    scene, objects, picked = selection.armatures(context_or_objects)
    with rest_frame(scene, objects):
        return _wire_from_bones(scene, objects, picked, bones, segment_length_mm, support, markers)


def _wire_from_bones(scene: Any, objects: list[Any], picked: dict[str, list[str]], bones: Iterable[str] | None,
                     segment_length_mm: float, support: str, markers: str) -> list[str]:
    settings = scene.bendit
    names: list[str] = []
    ends: list[tuple[str, str, list[float]]] = []
    branches: set[str] = set()
    for armature in objects:
        own = bones if bones is not None else picked.get(armature.name)
        if own is None:
            own = deform_bones(armature)
        chosen = set(own)
        for chain in chains(armature, own):
            points = rest_points(armature, chain)
            rod = _rod_of(settings, armature, chain)
            if rod is None:
                rod = settings.rods.add()
                rod.name = selection.unique_name(f"{armature.name}.{chain[0]}", settings.rods)
                rod.source, rod.armature, rod.bones = "BONES", armature, encode_chain(chain)
            rod.segment_length_mm, rod.support = segment_length_mm, support
            names.append(rod.name)
            ends += [(rod.name, "START", units.to_si(scene, points[0])),
                     (rod.name, "END", units.to_si(scene, points[-1]))]
            parent = armature.data.bones[chain[0]].parent
            if parent is not None and parent.name in chosen:
                branches.add(rod.name)
            tracked = {"TIP": chain[-1:], "JOINTS": chain, "NONE": []}[markers]
            for bone in tracked:
                if any(m.rod == rod.name and m.armature == armature and m.bone == bone for m in settings.markers):
                    continue
                marker = settings.markers.add()
                marker.name = selection.unique_name(bone, settings.markers)
                marker.rod, marker.armature, marker.bone = rod.name, armature, bone
                marker.s = rest_tail_fraction(armature, chain, bone)
    for hub, other in joints_between(ends):
        if _joined(settings, ends[hub][:2], ends[other][:2]):
            continue
        joint = settings.joints.add()
        (joint.rod_a, joint.end_a, _), (joint.rod_b, joint.end_b, _) = ends[hub], ends[other]
        joint.name = f"{joint.rod_a}.{joint.end_a.lower()}–{joint.rod_b}.{joint.end_b.lower()}"
    for rod in hung_branches(ends, branches):
        settings.rods[rod].support = "NONE"
    return names


def _rod_of(settings: Any, armature: bpy.types.Object, chain: Sequence[str]) -> Any:
    """The rod an earlier Wire from Bones made from this chain: running it again refreshes
    that rod (its markers, joints and the cables on it stay) instead of adding a twin."""
    for rod in settings.rods:
        if rod.source == "BONES" and rod.armature == armature and decode_chain(rod.bones) == list(chain):
            return rod
    return None


def _joined(settings: Any, a: tuple[str, str], b: tuple[str, str]) -> bool:
    return any({(j.rod_a, j.end_a), (j.rod_b, j.end_b)} == {a, b} for j in settings.joints)


def hung_branches(ends: Sequence[tuple[str, str, Sequence[float]]], branches: set[str]) -> set[str]:
    """Branch rods whose start is joined to something that holds it: a chain's end (held through
    that chain) or a root chain's start. Where only branch starts meet (two siblings off their
    parent's tail), the first keeps its support, so the joint is held."""
    hung: set[str] = set()
    for group in _end_groups(ends):
        held = any(ends[i][1] == "END" or ends[i][0] not in branches for i in group)
        starts = [ends[i][0] for i in group if ends[i][1] == "START" and ends[i][0] in branches]
        hung.update(starts if held else starts[1:])
    return hung
