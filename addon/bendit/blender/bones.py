"""Bone chains: rest polylines for rods, and posed tails for targets."""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import bpy
from mathutils import Vector

from .. import polyline
from ..spec.validate import DUPLICATE_POINT_TOLERANCE_M
from . import cables, joints, selection, units
from .evaluation import evaluated
from .markers import drop_marker
from .rest_frame import rest_frame

# A child's head this close to its parent's tail (relative to the parent's length) is at it.
_SAME_POINT = 1e-6


def _bridgeable(parent: Vector, gap: Vector, child: Vector) -> bool:
    """Whether a straight of wire across ``gap`` leaves the parent bone's direction and enters
    the child's each with a turn of 90° at most (a hair of round-off allowed): more would fold
    the wire back on itself."""
    return (gap.dot(parent) >= -_SAME_POINT * gap.length * parent.length
            and child.dot(gap) >= -_SAME_POINT * gap.length * child.length)


def _hangs_by_straight(parent: Vector, gap: Vector, child: Vector) -> bool:
    """Whether a branch can start with a straight across ``gap`` from its parent's tail: the
    straight may turn any way from the parent (a joint holds it there, not a bend) unless it runs
    straight back along the parent's wire, and it must not fold back along the branch (a turn
    into the branch of 90° at most, a hair of round-off allowed)."""
    scale = gap.length * parent.length
    back = gap.dot(parent) < 0 and gap.cross(parent).length <= _SAME_POINT * scale
    return not back and child.dot(gap) >= -_SAME_POINT * gap.length * child.length


def _gap(armature: bpy.types.Object, parent: Any, child: Any) -> tuple[Vector, Vector, Vector] | None:
    """(parent direction, gap from its tail to the child's head, child direction) in the world,
    or None where the head is at the tail."""
    mw = armature.matrix_world
    head, tail = mw @ parent.head_local, mw @ parent.tail_local
    gap = mw @ child.head_local - tail
    if gap.length <= _SAME_POINT * (tail - head).length:
        return None
    return tail - head, gap, mw @ child.tail_local - mw @ child.head_local


def _continues(armature: bpy.types.Object, parent: Any, child: Any) -> bool:
    """Whether a child bone goes on from its parent's tail along one wire: its head at the
    tail, or across a gap the wire bridges without turning back (_bridgeable). A child whose
    head sits at its parent's head, or a hair behind the tail, would fold the wire onto itself:
    it starts a rod of its own."""
    found = _gap(armature, parent, child)
    return found is None or _bridgeable(*found)


def bridge_from(armature: bpy.types.Object, chain: Sequence[str]) -> str:
    """The parent bone whose tail a branch's wire starts from, "" for none: a branch (a chain
    that starts off its parent's chain, _continues) whose head is off the parent's tail starts
    with a straight of wire from that tail, so it hangs on the parent's wire by a joint instead
    of floating, unless that straight would fold back (_hangs_by_straight)."""
    first = armature.data.bones[chain[0]]
    parent = first.parent
    found = None if parent is None else _gap(armature, parent, first)
    return parent.name if found is not None and _hangs_by_straight(*found) else ""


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


def _rest(armature: bpy.types.Object, chain: Sequence[str], bridge: str) -> tuple[list[Vector], list[int]]:
    mw = armature.matrix_world
    bones = [armature.data.bones[n] for n in chain]
    points, tail_index = _chain_points([mw @ b.head_local for b in bones], [mw @ b.tail_local for b in bones])
    if bridge and bridge in armature.data.bones:
        return [mw @ armature.data.bones[bridge].tail_local, *points], [i + 1 for i in tail_index]
    return points, tail_index


def rest_points(armature: bpy.types.Object, chain: Sequence[str], bridge: str = "") -> list[Vector]:
    """World-space rest-pose polyline of a chain, in scene units, from the tail of bone
    ``bridge`` if one is given (bridge_from)."""
    return _rest(armature, chain, bridge)[0]


def rest_tail_fraction(armature: bpy.types.Object, chain: Sequence[str], bone: str, bridge: str = "") -> float:
    """Arc-length fraction ``s`` of a bone's tail along the chain's rest polyline (measured along
    the chain, so a chain that touches itself still gives the bone's own tail)."""
    points, tail_index = _rest(armature, chain, bridge)
    arc = polyline.cumulative_lengths([tuple(p) for p in points])
    if not arc[-1] > 0:
        raise ValueError(f"{armature.name}: the chain from bone {chain[0]} has no length in the scene "
                         f"(an object scale of 0?)")
    return arc[tail_index[list(chain).index(bone)]] / arc[-1]


def posed_tail(armature_eval: bpy.types.Object, bone: str) -> Vector:
    """World-space tail of a posed bone of an *evaluated* armature (constraints, drivers)."""
    return armature_eval.matrix_world @ armature_eval.pose.bones[bone].tail


_MARKER_MODES = ("TIP", "JOINTS", "NONE")


def _tracked(chain: Sequence[str], markers: str) -> list[str]:
    """The bones of a chain that get a marker in ``markers`` mode."""
    return {"TIP": list(chain[-1:]), "JOINTS": list(chain), "NONE": []}[markers]


def check_options(scene: Any, segment_length_mm: float, support: str, markers: str) -> None:
    """Refuse a bad option before the scene changes (selection.check_rod_options)."""
    selection.check_rod_options(scene, segment_length_mm, support)
    if markers not in _MARKER_MODES:
        raise ValueError(f"markers must be one of {', '.join(_MARKER_MODES)}, got {markers!r}")


def wire_from_bones(context_or_objects: Any, bones: Iterable[str] | None = None,
                    segment_length_mm: float = 2.0, support: str = "CLAMP",
                    markers: str = "TIP", scene: Any = None) -> list[str]:
    """Add one rod per bone chain of the given armatures to ``scene``; return the rod names.

    ``context_or_objects`` is a context (its selected armatures, and its selected pose bones
    when in pose mode) or armature objects (their deforming bones, deform_bones, unless
    ``bones`` is given). ``scene`` defaults to the context's scene; an armature not in it is
    refused.
    ``markers``: ``"TIP"`` puts a marker on the last tail of each chain, ``"JOINTS"`` on every
    bone tail, ``"NONE"`` adds none; each marker's targets come from its bone's tail.
    Every argument is checked (ValueError) before the scene changes.

    Chains that meet (a branch starting at its parent chain's tail, or chain ends at one
    point) become separate rods joined in ``scene.bendit.joints`` (spec ``joints``); a branch
    whose start is joined, or any chain whose start meets another's end, is held through its
    joint (joints.hung_rods), so only the other chains get ``support``.

    Run again, it refreshes the rods it made (a chain grown, shortened or split since keeps
    the rod sharing its root, else most of its bones) and adds no twins: their markers, joints
    and the cables on them stay (each point where it was on the wire, on whichever refreshed rod
    runs through it), markers that follow a bone move to its tail on the new rest wire (and go
    where no rod holds the bone any more), and joints whose ends no longer meet go.
    """
    if isinstance(bones, str):
        raise ValueError("bones must be a list of bone names, not one string")
    bones = list(bones) if bones is not None else None  # read once per armature
    if bones == []:
        raise ValueError("bones is empty: name the bones to use, or pass None for every deforming bone")
    scene, objects, picked = selection.armatures(context_or_objects, scene)
    check_options(scene, segment_length_mm, support, markers)
    earlier = [ob for ob in {r.armature for r in scene.bendit.rods if r.source == "BONES"}
               if ob is not None and ob not in objects and evaluated(scene, ob)]
    with rest_frame(scene, [*objects, *earlier]):
        planned, gone = _plan(scene.bendit, objects, picked, bones)
        return selection.pick_rod_if_none(
            scene.bendit, _wire_from_bones(scene, planned, gone, segment_length_mm, support, markers))


@dataclass
class _Planned:
    """A chain to make a rod of: ``rod`` names the rod it refreshes (None: a new one)."""

    armature: Any
    chain: list[str]
    rod: str | None
    branch: bool  # its root's parent is one of the chosen bones
    bridge: str  # bridge_from, for a branch


def _plan(settings: Any, objects: list[Any], picked: dict[str, list[str]],
          bones: list[str] | None) -> tuple[list[_Planned], list[str]]:
    """The chains with the rods they refresh, and the rods a refresh leaves with no chain of
    their own (their bones now in another rod); raises before the scene changes."""
    metres_per_unit = units.metres_per_unit(settings.id_data)
    planned: list[_Planned] = []
    gone: list[str] = []
    for armature in objects:
        own = bones if bones is not None else picked.get(armature.name)
        if own is None:
            own = deform_bones(armature)
        chosen = set(own)
        found = chains(armature, chosen)
        matched, leftover = _match_rods(settings, armature, found)
        heads = [rest_points(armature, chain)[:2] for chain in found]
        for chain, rod, (head, second) in zip(found, matched, heads, strict=True):
            rest_tail_fraction(armature, chain, chain[-1])  # refuses a chain of no length
            _check_bone_lengths(armature, chain, metres_per_unit)
            parent = armature.data.bones[chain[0]].parent
            branch = parent is not None and parent.name in chosen
            # Siblings meeting at their heads stay joined there (a bridge would strand the others).
            near = _SAME_POINT * (second - head).length
            shared = sum((h - head).length <= near for h, _ in heads) > 1
            bridge = bridge_from(armature, chain) if branch and not shared else ""
            planned.append(_Planned(armature, chain, rod, branch, bridge))
        gone += leftover
    _check_gone(settings, gone, planned)
    return planned, gone


def _check_bone_lengths(armature: bpy.types.Object, chain: Sequence[str], metres_per_unit: float) -> None:
    """Refuse a bone the object's transform leaves of no length (within the spec's duplicate-point
    tolerance: a scale of 0 along it), naming it: its wire would repeat a point."""
    mw = armature.matrix_world
    for name in chain:
        bone = armature.data.bones[name]
        if (mw @ bone.tail_local - mw @ bone.head_local).length * metres_per_unit <= DUPLICATE_POINT_TOLERANCE_M:
            raise ValueError(f"{armature.name}: bone {name} has no length in the scene (an object scale "
                             "of 0 along it?)")


def _likeness(old: Sequence[str], new: Sequence[str]) -> tuple[bool, bool, int]:
    """How surely a rod made from chain ``old`` is the one chain ``new`` refreshes (higher is
    surer): the same chain, the same root bone, then the number of bones shared."""
    return list(old) == list(new), old[0] == new[0], len(set(old) & set(new))


def _match_rods(settings: Any, armature: Any, found: list[list[str]]) -> tuple[list[str | None], list[str]]:
    """The rod each chain refreshes (an earlier Wire from Bones rod of this armature sharing
    bones with it, each rod used once, surest pairs first), and the rods left over that share
    bones with a chain (keeping those would make twins) or lost a bone."""
    rods = [r for r in settings.rods if r.source == "BONES" and r.armature == armature]
    pairs = sorted(((_likeness(decode_chain(r.bones), chain), i, r.name)
                    for i, chain in enumerate(found) for r in rods), key=lambda p: p[0], reverse=True)
    matched: list[str | None] = [None] * len(found)
    for (_, _, shared), i, name in pairs:
        if shared and matched[i] is None and name not in matched:
            matched[i] = name
    covered = {bone for chain in found for bone in chain}
    leftover = [r.name for r in rods if r.name not in matched
                and (covered & set(decode_chain(r.bones)) or not _readable(armature, r))]
    return matched, leftover


def _readable(armature: bpy.types.Object, rod: Any) -> bool:
    """Whether every bone of a rod's chain is still in the rig (one deleted: no wire can be read)."""
    return all(bone in armature.data.bones for bone in decode_chain(rod.bones))


def _check_gone(settings: Any, gone: list[str], planned: list[_Planned]) -> None:
    """Refuse to drop a rod that carries something a refresh cannot move: cables, guides, and
    markers other than those following a bone now in another rod or deleted (_orphan)."""
    held = {(p.armature.name, bone) for p in planned for bone in p.chain}
    for rod in gone:
        users = cables.cables_on(settings, rod)
        users += [m.name for m in settings.markers if m.rod == rod and not _orphan(m)
                  and (m.armature is None or (m.armature.name, m.bone) not in held)]
        if users:
            raise ValueError(f"Rod {rod}'s bones now belong to another wire, so the rod goes: "
                             f"first remove or move {', '.join(users)} on it")


def _orphan(marker: Any) -> bool:
    """A marker following a bone deleted from its rig: it has no tail to sit at or take targets from."""
    return marker.armature is not None and bool(marker.bone) and marker.bone not in marker.armature.data.bones


def _wire_from_bones(scene: Any, planned: list[_Planned], gone: list[str], segment_length_mm: float,
                     support: str, markers: str) -> list[str]:
    settings = scene.bendit
    cable_points = _cable_points_on(scene, [p.rod for p in planned if p.rod is not None])
    for rod in gone:
        settings.rods.remove(settings.rods.find(rod))
    for i in reversed(range(len(settings.markers))):
        if settings.markers[i].rod in gone and _orphan(settings.markers[i]):
            drop_marker(settings, i)
    names: list[str] = []
    ends: list[tuple[str, str, list[float]]] = []
    branches: set[str] = set()
    for p in planned:
        rod = settings.rods[p.rod] if p.rod is not None else _new_rod(settings, p.armature, p.chain)
        rod.bones, rod.segment_length_mm, rod.support = encode_chain(p.chain), segment_length_mm, support
        rod.bridge_from = p.bridge
        names.append(rod.name)
        points = rest_points(p.armature, p.chain, p.bridge)
        ends += [(rod.name, "START", units.to_si(scene, points[0])),
                 (rod.name, "END", units.to_si(scene, points[-1]))]
        if p.branch:
            branches.add(rod.name)
    _follow_cable_points(scene, cable_points, names)
    ends += _earlier_ends(scene, names)
    follow_rig(settings, [p.armature for p in planned])
    _drop_unwired_markers(settings, [p.armature for p in planned])
    for p, rod_name in zip(planned, names, strict=True):
        for bone in _tracked(p.chain, markers):
            _ensure_marker(settings, settings.rods[rod_name], p.chain, bone)
    joints.connect(settings, ends, branches, set(gone))
    return names


def _wire(rod: Any) -> list[list[float]]:
    """A bone rod's rest wire as it reads now (scene units)."""
    return [list(p) for p in rest_points(rod.armature, decode_chain(rod.bones), rod.bridge_from)]


def _cable_points_on(scene: Any, rods: list[str]) -> list[tuple[Any, list[float]]]:
    """Each cable attachment and guide on these rods, with where it is on the rod's wire before
    a refresh changes the rod's chain (a split moves part of the chain to another rod)."""
    settings, out = scene.bendit, []
    for name in rods:
        rod = settings.rods[name]
        if not _readable(rod.armature, rod):
            continue
        wire = _wire(rod)
        for cable in settings.cables:
            for point in (cable, *cable.guides):
                if point.rod == name:
                    out.append((point, polyline.point_at_fraction(wire, point.s)))
    return out


def _follow_cable_points(scene: Any, cable_points: list[tuple[Any, list[float]]], names: list[str]) -> None:
    """Each cable point back where it was, on whichever of the refreshed rods now runs through it
    (as a marker follows its bone); one no rod runs through any more keeps its rod and s."""
    wires = {name: _wire(scene.bendit.rods[name]) for name in names}
    for point, place in cable_points:
        (s, distance), name = min(((polyline.nearest_fraction(wire, place), name) for name, wire in wires.items()),
                                  key=lambda found: found[0][1])
        if distance <= _SAME_POINT * polyline.cumulative_lengths(wires[name])[-1]:
            point.rod, point.s = name, s


def _earlier_ends(scene: Any, names: list[str]) -> list[tuple[str, str, list[float]]]:
    """The ends of the bone rods this call did not make (an earlier call's, another rig's), so
    that a chain wired later joins one it meets and hangs there (joints.connect)."""
    out = []
    for rod in scene.bendit.rods:
        if (rod.source != "BONES" or rod.name in names or rod.armature is None
                or not evaluated(scene, rod.armature) or not _readable(rod.armature, rod)):
            continue
        wire = _wire(rod)
        out += [(rod.name, "START", units.to_si(scene, wire[0])), (rod.name, "END", units.to_si(scene, wire[-1]))]
    return out


def _new_rod(settings: Any, armature: bpy.types.Object, chain: Sequence[str]) -> Any:
    rod = settings.rods.add()
    rod.name = selection.unique_name(f"{armature.name}.{chain[0]}", settings.rods)
    rod.source, rod.armature = "BONES", armature
    return rod


def _ensure_marker(settings: Any, rod: Any, chain: Sequence[str], bone: str) -> None:
    """A marker on ``rod`` following ``bone``, unless there is one (a refresh keeps it)."""
    if any(m.rod == rod.name and m.armature == rod.armature and m.bone == bone for m in settings.markers):
        return
    marker = settings.markers.add()
    marker.name = selection.unique_name(bone, settings.markers)
    marker.rod, marker.armature, marker.bone = rod.name, rod.armature, bone
    marker.s = rest_tail_fraction(rod.armature, chain, bone, rod.bridge_from)


def _home(settings: Any, marker: Any) -> tuple[Any, list[str]] | None:
    """The rod (and its chain) a marker following a bone sits on: its own rod where that rod's
    chain holds the bone, else the rod of the same rig whose chain now does. None for a
    marker on any other rod (a curve's, another rig's): there its ``s`` is the user's."""
    own = settings.rods.get(marker.rod)
    if marker.armature is None or not marker.bone or (
            own is not None and not (own.source == "BONES" and own.armature == marker.armature)):
        return None
    for rod in ([own] if own is not None else []) + list(settings.rods):
        if rod.source == "BONES" and rod.armature == marker.armature:
            chain = decode_chain(rod.bones)
            if marker.bone in chain and all(b in marker.armature.data.bones for b in chain):
                return rod, chain
    return None


def marker_spec(settings: Any, marker: Any) -> dict[str, Any]:
    """A marker as the spec has it. One following a bone of a bone rod sits at that bone's
    tail on the rig as it is now, not where it was when the marker was made; read it at the
    rest frame (rest_frame), like the rods."""
    home = _home(settings, marker)
    if home is None:
        return {"name": marker.name, "rod": marker.rod, "s": marker.s}
    rod, chain = home
    return {"name": marker.name, "rod": rod.name,
            "s": rest_tail_fraction(rod.armature, chain, marker.bone, rod.bridge_from)}


def _holding(settings: Any, armature: bpy.types.Object, bone: str) -> str | None:
    """The bone rod of ``armature`` whose chain holds ``bone``, if any."""
    return next((r.name for r in settings.rods if r.source == "BONES" and r.armature == armature
                 and bone in decode_chain(r.bones)), None)


def check_marker_bone(settings: Any, rod_name: str, armature: bpy.types.Object | None, bone: str) -> None:
    """Refuse a marker on a bone rod of ``armature`` following a bone that rod's chain does not
    hold: the next refresh would move it to the rod holding the bone (follow_rig) or, where no rod
    does (a control bone), delete it with its targets (_drop_unwired_markers). On other rods (a
    curve's, another rig's) a marker may follow any bone: its ``s`` is the user's."""
    rod = settings.rods[rod_name]
    if not bone or armature is None or rod.source != "BONES" or rod.armature != armature:
        return
    chain = decode_chain(rod.bones)
    if bone in chain:
        return
    holder = _holding(settings, armature, bone)
    if holder is not None:
        raise ValueError(f"Bone {bone} of {armature.name} is on rod {holder}, not {rod_name}: "
                         f"add its marker to rod {holder}")
    raise ValueError(f"Bone {bone} of {armature.name} is on no wire (a control bone?): a marker on rod "
                     f"{rod_name} follows one of its bones {', '.join(chain)}")


def follow_rig(settings: Any, armatures: Iterable[bpy.types.Object]) -> None:
    """Move the markers following bones of ``armatures`` to their bones' tails (marker_spec)."""
    names = {ob.name for ob in armatures}
    for marker in settings.markers:
        if marker.armature is not None and marker.armature.name in names:
            place = marker_spec(settings, marker)
            marker.rod, marker.s = place["rod"], place["s"]


def _drop_unwired_markers(settings: Any, armatures: Iterable[bpy.types.Object]) -> None:
    """Remove markers following a bone of ``armatures`` that no rod of their rig holds now (a
    chain cut short, say in pose mode): their tails are off the wire, their targets unreachable.
    A marker the user put on another kind of rod keeps its place (_home)."""
    names = {ob.name for ob in armatures}
    for i in reversed(range(len(settings.markers))):
        marker = settings.markers[i]
        if marker.armature is None or marker.armature.name not in names or not marker.bone:
            continue
        own = settings.rods.get(marker.rod)
        on_rig = own is None or (own.source == "BONES" and own.armature == marker.armature)
        if on_rig and _home(settings, marker) is None:
            drop_marker(settings, i)
