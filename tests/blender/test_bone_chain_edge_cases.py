"""Rigs whose bones do not simply run tail to head: the wire never folds back on itself, every
piece stays held, stored chains survive any bone name, and markers sit at their own bone's tail."""

from __future__ import annotations

import itertools
import math

import bpy
import pytest
from bendit import blender as bb
from bendit.blender import compat
from bendit.blender.scene_to_spec import SpecError
from bendit.spec import validate_spec
from conftest import assert_close


def _rig(scene: bpy.types.Scene, name: str, bones: list[dict]) -> bpy.types.Object:
    """An armature from ``bones``: dicts of name, head, tail and optionally parent."""
    ob = bpy.data.objects.new(name, bpy.data.armatures.new(name))
    scene.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    with bpy.context.temp_override(active_object=ob, object=ob):
        bpy.ops.object.mode_set(mode="EDIT")
        for b in bones:
            edit = ob.data.edit_bones.new(b["name"])
            edit.head, edit.tail = b["head"], b["tail"]
            if "parent" in b:
                edit.parent = ob.data.edit_bones[b["parent"]]
        bpy.ops.object.mode_set(mode="OBJECT")
    return ob


def _spec(scene: bpy.types.Scene) -> dict:
    pose = scene.bendit.poses.add()
    pose.name = "rest"
    return bb.scene_to_spec(scene, validate=False)


@pytest.mark.parametrize("head", [(0.0, 0.0, 0.0), (0.03 - 1e-7, 0.0, 0.0)])
def test_a_child_that_would_turn_the_wire_back_starts_a_joined_rod(scene, head):
    # Its head at the parent's head, or a hair short of its tail: bridging to it folds back.
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.03, 0, 0)},
                              {"name": "b", "head": head, "tail": (head[0], 0.03, 0), "parent": "a"}])
    rods = bb.wire_from_bones([rig])
    assert sorted(rods) == ["rig.a", "rig.b"]
    spec = _spec(scene)
    assert validate_spec(spec) == []
    assert [len(r["points"]) for r in spec["rods"]] == [2, 2]
    (joint,) = spec["joints"]
    assert {joint["a"]["rod"], joint["b"]["rod"]} == {"rig.a", "rig.b"}
    assert [s["rod"] for s in spec["supports"]] == ["rig.a"]  # b hangs on its joint


def test_a_disconnected_child_ahead_of_its_parent_is_bridged_in_one_rod(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.03, 0, 0)},
                              {"name": "b", "head": (0.035, 0, 0.002), "tail": (0.06, 0, 0.01), "parent": "a"}])
    (rod,) = bb.wire_from_bones([rig])
    assert len(_spec(scene)["rods"][0]["points"]) == 4  # the gap is a straight of wire


def test_siblings_meeting_away_from_their_parent_keep_one_support(scene):
    rig = _rig(scene, "rig", [{"name": "root", "head": (0, 0, 0), "tail": (0, 0, 0.03)},
                              {"name": "L", "head": (0.02, 0, 0.04), "tail": (0.05, 0, 0.06), "parent": "root"},
                              {"name": "R", "head": (0.02, 0, 0.04), "tail": (-0.01, 0, 0.06), "parent": "root"}])
    bb.wire_from_bones([rig])
    spec = _spec(scene)
    assert validate_spec(spec) == []
    assert sorted(s["rod"] for s in spec["supports"]) == ["rig.L", "rig.root"]


def test_unparented_chains_drawn_end_to_start_are_held_once_not_clamped_mid_wire(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.04, 0, 0)},
                              {"name": "b", "head": (0.04, 0, 0), "tail": (0.08, 0, 0)}])
    bb.wire_from_bones([rig])
    spec = _spec(scene)
    assert validate_spec(spec) == [] and len(spec["joints"]) == 1
    assert [s["rod"] for s in spec["supports"]] == ["rig.a"]


def test_unparented_chains_closing_a_loop_keep_one_support(scene):
    corners = [(0, 0, 0), (0.04, 0, 0), (0.04, 0, 0.04), (0, 0, 0.04)]
    rig = _rig(scene, "rig", [{"name": f"e{i}", "head": corners[i], "tail": corners[(i + 1) % 4]}
                              for i in range(4)])
    bb.wire_from_bones([rig])
    spec = _spec(scene)
    assert len(spec["joints"]) == 4
    assert [s["rod"] for s in spec["supports"]] == ["rig.e0"]


def test_bone_names_with_commas_survive_and_a_renamed_bone_is_named(scene):
    rig = _rig(scene, "rig", [{"name": "upper,L", "head": (0, 0, 0), "tail": (0.03, 0, 0)},
                              {"name": "lower,L", "head": (0.03, 0, 0), "tail": (0.05, 0, 0.01),
                               "parent": "upper,L"}])
    bb.wire_from_bones([rig])
    assert len(_spec(scene)["rods"][0]["points"]) == 3
    rig.data.bones["lower,L"].name = "shin"
    with pytest.raises(SpecError, match="has no bone 'lower,L'"):
        bb.scene_to_spec(scene, validate=False)


def test_a_chains_marker_sits_at_its_own_tail_where_the_chain_touches_itself(scene):
    # A triangle whose last tail lands back on the first bone's head.
    corners = [(0, 0, 0), (0.03, 0, 0), (0.015, 0, 0.026), (0, 0, 0)]
    rig = _rig(scene, "ring", [{"name": f"r{i}", "head": corners[i], "tail": corners[i + 1],
                               **({"parent": f"r{i - 1}"} if i else {})} for i in range(3)])
    bb.wire_from_bones([rig], markers="JOINTS")
    sides = [math.dist(p, q) for p, q in itertools.pairwise(corners)]
    expected = [sum(sides[:k + 1]) / sum(sides) for k in range(3)]
    assert [m.s for m in scene.bendit.markers] == pytest.approx(expected, abs=1e-6)


def test_pose_bones_picked_in_one_armature_take_nothing_from_another(scene):
    a = _rig(scene, "A", [{"name": "a0", "head": (0, 0, 0), "tail": (0.03, 0, 0)}])
    b = _rig(scene, "B", [{"name": "b0", "head": (0, 0.1, 0), "tail": (0.03, 0.1, 0)}])
    for ob in (a, b):
        ob.select_set(True)
    bpy.context.view_layer.objects.active = a
    bpy.ops.object.mode_set(mode="POSE")
    try:
        for ob, pick in ((a, True), (b, False)):
            for bone in ob.data.bones:
                compat.set_bone_selected(ob, bone.name, pick)
        assert bb.wire_from_bones(bpy.context) == ["A.a0"]
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")


def test_an_animated_armature_object_gives_its_rest_wire_at_the_start_frame(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.03, 0, 0)}])
    scene.frame_start = 1
    for frame, z in ((1, 0.0), (11, 0.05)):
        rig.location = (0.0, 0.0, z)
        rig.keyframe_insert("location", frame=frame)
    scene.frame_set(6, subframe=0.25)
    bb.wire_from_bones([rig])
    points = _spec(scene)["rods"][0]["points"]
    assert [c for p in points for c in p] == pytest.approx([0, 0, 0, 0.03, 0, 0], abs=1e-7)
    assert (scene.frame_current, scene.frame_subframe) == (6, pytest.approx(0.25))


def test_a_whole_armature_leaves_its_control_bones_out(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.03, 0, 0)},
                              {"name": "b", "head": (0.03, 0, 0), "tail": (0.05, 0, 0.01), "parent": "a"},
                              {"name": "ik", "head": (0.06, 0, 0.02), "tail": (0.07, 0, 0.02)}])
    rig.data.bones["ik"].use_deform = False
    assert bb.wire_from_bones([rig]) == ["rig.a"]
    assert bb.wire_from_bones([rig], bones=["ik"]) == ["rig.ik"]  # asked for by name: made


def test_wire_from_bones_run_again_refreshes_its_rods_and_adds_no_twins(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.03, 0, 0)},
                              {"name": "b", "head": (0, 0, 0), "tail": (0, 0.03, 0), "parent": "a"}])
    first = bb.wire_from_bones([rig], markers="JOINTS")
    settings = scene.bendit
    counts = len(settings.rods), len(settings.markers), len(settings.joints)
    assert counts == (2, 2, 1)
    again = bb.wire_from_bones([rig], markers="JOINTS", segment_length_mm=1.0)
    assert again == first
    assert (len(settings.rods), len(settings.markers), len(settings.joints)) == counts
    assert [r.segment_length_mm for r in settings.rods] == [1.0, 1.0]
    spec = _spec(scene)
    assert validate_spec(spec) == []
    assert [s["rod"] for s in spec["supports"]] == ["rig.a"]  # b still hangs on its joint


@pytest.mark.parametrize("tail", [(0.03, 0.03, 0), (0.06, 0.002, 0)], ids=["turning", "jogging"])
def test_a_child_off_to_the_side_of_its_parents_tail_is_bridged_in_one_rod(scene, tail):
    # The bridge turns 90° from the parent (and, jogging, 90° back): bends, not a fold back (it
    # had been left floating as a rod of its own with a clamp in mid-air).
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.03, 0, 0)},
                              {"name": "b", "head": (0.03, 0.002, 0), "tail": tail, "parent": "a"}])
    (rod,) = bb.wire_from_bones([rig])
    assert_close(_spec(scene)["rods"][0]["points"], [[0, 0, 0], [0.03, 0, 0], [0.03, 0.002, 0], list(tail)], 1e-7)


@pytest.mark.parametrize("z", [0.0999, 0.09], ids=["a hair below", "10 mm below"])
def test_arms_whose_shoulders_sit_below_the_chests_tail_hang_on_it(scene, z):
    # The straight from the chest's tail turns more than 90° from the chest: each arm had been
    # left a rod of its own, clamped in mid-air, though nothing folds back along it.
    rig = _rig(scene, "rig", [{"name": "chest", "head": (0, 0, 0), "tail": (0, 0, 0.1)},
                              {"name": "L", "head": (0.01, 0, z), "tail": (0.05, 0, z), "parent": "chest"},
                              {"name": "R", "head": (-0.01, 0, z), "tail": (-0.05, 0, z), "parent": "chest"}])
    bb.wire_from_bones([rig])
    spec = _spec(scene)
    assert validate_spec(spec) == []
    rods = {r["name"]: r["points"] for r in spec["rods"]}
    assert_close([rods["rig.L"][0], rods["rig.R"][0]], [[0, 0, 0.1], [0, 0, 0.1]], 1e-7)
    assert sorted((j["a"]["rod"], j["b"]["rod"]) for j in spec["joints"]) == [("rig.chest", "rig.L"),
                                                                               ("rig.chest", "rig.R")]
    assert [s["rod"] for s in spec["supports"]] == ["rig.chest"]


def test_a_branch_with_a_gap_starts_at_its_parents_tail_and_hangs_on_its_joint(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0, 0, 0.03)},
                              {"name": "b", "head": (0, 0, 0.03), "tail": (0.02, 0, 0.05), "parent": "a"},
                              {"name": "c", "head": (0, 0, 0.035), "tail": (-0.02, 0, 0.055), "parent": "a"}])
    bb.wire_from_bones([rig], markers="JOINTS")
    spec = _spec(scene)
    assert validate_spec(spec) == []
    rods = {r["name"]: r["points"] for r in spec["rods"]}
    assert_close(rods["rig.c"], [[0, 0, 0.03], [0, 0, 0.035], [-0.02, 0, 0.055]], 1e-7)
    joined = sorted((j["a"]["rod"], j["b"]["rod"]) for j in spec["joints"])
    assert joined == [("rig.a", "rig.b"), ("rig.a", "rig.c")]
    assert [s["rod"] for s in spec["supports"]] == ["rig.a"]
    marker = next(m for m in spec["markers"] if m["name"] == "c")
    assert marker["rod"] == "rig.c" and marker["s"] == pytest.approx(1.0)
