"""Joints between rod ends that meet (spec ``joints``), and which rods hang on them instead of
taking their own support: shared by bone chains and curve splines."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

# Rod ends closer than this (metres) meet in one joint; the spec allows 1e-6 m.
JOINT_TOLERANCE_M = 5e-7

Ends = Sequence[tuple[str, str, Sequence[float]]]  # (rod, "START"|"END", SI point)


def connect(settings: Any, ends: Ends, branches: set[str], gone: set[str]) -> None:
    """Join the rod ends that meet (no twin of a joint already there), remove the joints a
    refresh undid, and take the support off the rods that hang on a joint (hung_rods)."""
    _drop_undone_joints(settings, ends, gone)
    _drop_off_star(settings, ends)
    for hub, other in joints_between(ends):
        if _joined(settings, ends[hub][:2], ends[other][:2]):
            continue
        joint = settings.joints.add()
        (joint.rod_a, joint.end_a, _), (joint.rod_b, joint.end_b, _) = ends[hub], ends[other]
        joint.name = label(joint)
    for rod in hung_rods(ends, branches):
        settings.rods[rod].support = "NONE"


def label(joint: Any) -> str:
    """A joint's name: the two rod ends it joins."""
    return f"{joint.rod_a}.{joint.end_a.lower()}–{joint.rod_b}.{joint.end_b.lower()}"


def _end_groups(ends: Ends) -> list[list[int]]:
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


def joints_between(ends: Ends) -> list[tuple[int, int]]:
    """Joints ``(hub, other)`` among rod ends given as ``(rod, "START"|"END", SI point)``.

    Ends meeting at one point are joined to one hub each (a star, never a cycle): the tail of
    the chain the others branch from when there is one, else the first end listed.
    """
    joints = []
    for group in _end_groups(ends):
        hub = next((i for i in group if ends[i][1] == "END"), group[0])
        joints.extend((hub, i) for i in group if i != hub)
    return joints


def _drop_undone_joints(settings: Any, ends: Ends, gone: set[str]) -> None:
    """Remove the joints a refresh undid: on a rod that went, or between refreshed rod ends
    that no longer meet (a joint holds its ends together, so a stale one bends the wire)."""
    where = {(rod, end): point for rod, end, point in ends}
    for i in reversed(range(len(settings.joints))):
        joint = settings.joints[i]
        a, b = where.get((joint.rod_a, joint.end_a)), where.get((joint.rod_b, joint.end_b))
        apart = a is not None and b is not None and math.dist(a, b) > JOINT_TOLERANCE_M
        if apart or {joint.rod_a, joint.rod_b} & gone:
            settings.joints.remove(i)


def _drop_off_star(settings: Any, ends: Ends) -> None:
    """Ends that meet are joined as their star (joints_between): a joint an earlier call made
    between two other ends of it (siblings wired before the chain they branch from) goes."""
    star = {frozenset({ends[h][:2], ends[o][:2]}) for h, o in joints_between(ends)}
    groups = [{ends[i][:2] for i in group} for group in _end_groups(ends)]
    for i in reversed(range(len(settings.joints))):
        joint = settings.joints[i]
        pair = frozenset({(joint.rod_a, joint.end_a), (joint.rod_b, joint.end_b)})
        if pair not in star and any(pair <= group for group in groups):
            settings.joints.remove(i)


def _joined(settings: Any, a: tuple[str, str], b: tuple[str, str]) -> bool:
    return any({(j.rod_a, j.end_a), (j.rod_b, j.end_b)} == {a, b} for j in settings.joints)


def hung_rods(ends: Ends, branches: set[str]) -> set[str]:
    """Rods whose start is joined to something that holds it: another rod's end (held through
    that rod: two unparented bones drawn end to start are one wire, so are two splines) or,
    for a branch, a root rod's start. Where only branch starts meet (two siblings off their
    parent's tail; for curves, where every rod counts as a branch, two splines starting at one
    point), the first keeps its support, so the joint is held; and wherever that leaves a set
    of joined rods with no support at all (rods closing a loop), its first root rod keeps it."""
    hung: set[str] = set()
    for group in _end_groups(ends):
        at_end = any(ends[i][1] == "END" for i in group)
        held = at_end or any(ends[i][0] not in branches for i in group)
        starts = [ends[i][0] for i in group if ends[i][1] == "START" and (at_end or ends[i][0] in branches)]
        hung.update(starts if held else starts[1:])
    for rods in _joined_rods(ends):
        if rods <= hung:
            order = [name for name, _, _ in ends if name in rods]
            hung.discard(next((r for r in order if r not in branches), order[0]))
    return hung


def _joined_rods(ends: Ends) -> list[set[str]]:
    """The rods of ``ends`` in sets that joints connect."""
    sets: list[set[str]] = [{name} for name in dict.fromkeys(name for name, _, _ in ends)]
    for group in _end_groups(ends):
        names = {ends[i][0] for i in group}
        merged = set().union(*(s for s in sets if s & names))
        sets = [s for s in sets if not s & names] + [merged]
    return sets
