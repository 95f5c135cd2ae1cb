"""Bone chains become rods whose points are the rest-pose joints in SI world space."""

from __future__ import annotations

import bpy
import example_scenes as ex
import pytest
from bendit import blender as bb
from bendit.blender import bones, compat
from conftest import assert_close

# Dyadic coordinates are exact in Blender's float32 storage, so 1e-9 m is a fair tolerance.
JOINTS = [(0.0, 0.0, 0.0), (0.046875, 0.0, 0.0), (0.078125, 0.0, 0.015625),
          (0.1015625, 0.0, 0.0)]
OFFSET = (0.25, -0.5, 0.125)


def _rig(scene: bpy.types.Scene) -> bpy.types.Object:
    rig = ex.chain_rig(scene, "rig", JOINTS, location=OFFSET)
    rig.scale = (2.0, 2.0, 2.0)
    return rig


def test_chain_points_are_world_joints_in_metres(scene):
    rig = _rig(scene)
    (rod,) = bb.wire_from_bones([rig])
    spec = bb.scene_to_spec(scene, validate=False)
    (points,) = [r["points"] for r in spec["rods"] if r["name"] == rod]
    expected = [[o + 2.0 * c for o, c in zip(OFFSET, j, strict=True)] for j in JOINTS]
    assert_close(points, expected, 1e-9)
    assert spec["supports"] == [{"rod": rod, "s": 0.0, "type": "clamp"}]


def test_unit_scale_converts_scene_units_to_metres(scene):
    scene.unit_settings.scale_length = 0.001  # the rig is modelled in millimetres
    rig = ex.chain_rig(scene, "rig", [[1000 * c for c in j] for j in JOINTS])
    bb.wire_from_bones([rig])
    points = bb.scene_to_spec(scene, validate=False)["rods"][0]["points"]
    assert_close(points, [list(j) for j in JOINTS], 1e-9)


def test_rotated_rig_is_read_in_world_space(scene):
    rig = ex.chain_rig(scene, "rig", JOINTS)
    rig.rotation_euler = (0.0, 0.0, 1.5707963267948966)
    bb.wire_from_bones([rig])
    points = bb.scene_to_spec(scene, validate=False)["rods"][0]["points"]
    # A quarter turn about z maps (x, y, z) to (-y, x, z); float32 rotation limits it to 1e-7.
    assert_close(points, [[-y, x, z] for x, y, z in JOINTS], 1e-7)


def test_branches_become_separate_rods_and_tip_markers(scene):
    rig = ex.chain_rig(scene, "rig", JOINTS)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    branch = rig.data.edit_bones.new("branch")
    branch.head, branch.tail = JOINTS[1], (0.046875, 0.03125, 0.0)
    branch.parent = rig.data.edit_bones["rig.0"]
    bpy.ops.object.mode_set(mode="OBJECT")
    rods = bb.wire_from_bones([rig])
    assert sorted(rods) == ["rig.branch", "rig.rig.0", "rig.rig.1"]
    markers = {m.name: (m.rod, m.bone, round(m.s, 9)) for m in scene.bendit.markers}
    assert markers == {"rig.2": ("rig.rig.1", "rig.2", 1.0),
                       "branch": ("rig.branch", "branch", 1.0),
                       "rig.0": ("rig.rig.0", "rig.0", 1.0)}


def test_joint_markers_sit_at_bone_tails(scene):
    rig = ex.chain_rig(scene, "rig", JOINTS)
    bb.wire_from_bones([rig], markers="JOINTS")
    lengths = [0.046875, 0.046875 + (0.03125**2 + 0.015625**2) ** 0.5]
    total = lengths[-1] + (0.0234375**2 + 0.015625**2) ** 0.5
    s = [m.s for m in scene.bendit.markers]
    assert_close(s, [lengths[0] / total, lengths[1] / total, 1.0], 1e-6)


def test_selected_pose_bones_limit_the_chain(scene):
    rig = ex.chain_rig(scene, "rig", JOINTS)
    bpy.context.view_layer.objects.active = rig
    rig.select_set(True)
    bpy.ops.object.mode_set(mode="POSE")
    for bone in rig.data.bones:
        compat.set_bone_selected(rig, bone.name, bone.name in {"rig.0", "rig.1"})
    assert bpy.ops.bendit.wire_from_bones() == {"FINISHED"}
    bpy.ops.object.mode_set(mode="OBJECT")
    assert bones.decode_chain(scene.bendit.rods[0].bones) == ["rig.0", "rig.1"]


def test_nothing_selected_is_reported_not_raised_as_traceback(scene):
    with pytest.raises(RuntimeError, match="Select an armature"):
        bpy.ops.bendit.wire_from_bones()
    assert len(scene.bendit.rods) == 0


def test_scene_without_wire_is_refused(scene):
    with pytest.raises(bb.SpecError, match="No wire yet"):
        bb.scene_to_spec(scene)


# A branching rig: a stem, a two-bone chain and a side branch meeting at the stem's tail, and
# a second root chain starting where the first one does.
STEM = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.03125)]
UPPER = [(0.0, 0.0, 0.03125), (0.0234375, 0.0, 0.0546875), (0.046875, 0.0, 0.0625)]
SIDE = [(0.0, 0.0, 0.03125), (-0.0234375, 0.015625, 0.0546875)]
TWIN = [(0.0, 0.0, 0.0), (0.0, -0.03125, 0.0)]


def _branching_rig(scene: bpy.types.Scene) -> bpy.types.Object:
    rig = ex.chain_rig(scene, "rig", [*STEM, *UPPER[1:]], location=OFFSET)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    edit = rig.data.edit_bones
    side = edit.new("side")
    side.head, side.tail, side.parent = SIDE[0], SIDE[1], edit["rig.0"]
    twin = edit.new("twin")
    twin.head, twin.tail = TWIN
    bpy.ops.object.mode_set(mode="OBJECT")
    return rig


def test_meeting_chains_become_joined_rods(scene):
    rig = _branching_rig(scene)
    rods = bb.wire_from_bones([rig])
    assert sorted(rods) == ["rig.rig.0", "rig.rig.1", "rig.side", "rig.twin"]
    spec = bb.scene_to_spec(scene, validate=False)
    points = {r["name"]: r["points"] for r in spec["rods"]}
    shifted = {name: [[o + c for o, c in zip(OFFSET, p, strict=True)] for p in chain]
               for name, chain in (("rig.rig.0", STEM), ("rig.rig.1", UPPER),
                                   ("rig.side", SIDE), ("rig.twin", TWIN))}
    for name, expected in shifted.items():
        assert_close(points[name], expected, 1e-9)
    joints = {(j["a"]["rod"], j["a"]["end"], j["b"]["rod"], j["b"]["end"]) for j in spec["joints"]}
    assert joints == {("rig.rig.0", "end", "rig.rig.1", "start"),
                      ("rig.rig.0", "end", "rig.side", "start"),
                      ("rig.rig.0", "start", "rig.twin", "start")}
    ends = {"start": 0, "end": -1}
    for j in spec["joints"]:
        a, b = (points[j[k]["rod"]][ends[j[k]["end"]]] for k in ("a", "b"))
        assert_close(a, b, 1e-9)
    # Branches hang on their joint; the two root chains keep their clamps.
    assert {(s["rod"], s["type"]) for s in spec["supports"]} == {("rig.rig.0", "clamp"),
                                                                ("rig.twin", "clamp")}


@pytest.mark.parametrize("stem_first", [True, False])
def test_chains_wired_in_two_calls_join_where_they_meet(scene, stem_first):
    # Wired stem first, the branches had been joined only to each other and clamped in mid-air
    # at the stem's tail, the stem carrying nothing (branching-rigs audit).
    rig = _branching_rig(scene)
    calls = [["rig.0"], ["rig.1", "side"]]
    for chosen in calls if stem_first else calls[::-1]:
        bb.wire_from_bones([rig], bones=chosen)
    spec = bb.scene_to_spec(scene, validate=False)
    joints = {(j["a"]["rod"], j["a"]["end"], j["b"]["rod"], j["b"]["end"]) for j in spec["joints"]}
    hub = {("rig.rig.0", "end"), ("rig.rig.1", "start"), ("rig.side", "start")}
    assert len(joints) == 2 and all({(a, ea), (b, eb)} <= hub for a, ea, b, eb in joints)
    assert {(s["rod"], s["type"]) for s in spec["supports"]} == {("rig.rig.0", "clamp")}


def test_joined_rig_spec_simulates_under_gravity(scene, tmp_path):
    import json
    import subprocess
    import sys

    from bendit.spec import validate_spec

    scene.bendit.use_gravity = True
    bb.wire_from_bones([_branching_rig(scene)])
    pose = scene.bendit.poses.add()
    pose.name, pose.frame = "rest", 1
    path = bb.save_spec(scene, str(tmp_path / "rig.json"))
    spec = json.loads(open(path).read())
    assert validate_spec(spec) == [] and len(spec["joints"]) == 3
    out = tmp_path / "result.json"
    run = subprocess.run([sys.executable, "-m", "bendit", "simulate", path, "-o", str(out),
                          "--quiet"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    (solved,) = json.loads(out.read_text())["poses"]
    assert solved["converged"]
    shape = solved["points"]
    # Joined ends are one node of the solve: they stay together while the wire sags.
    for j in spec["joints"]:
        a, b = (shape[j[k]["rod"]][0 if j[k]["end"] == "start" else -1] for k in ("a", "b"))
        assert_close(a, b, 1e-9)
    # The branches hang on the stem: its weight moves their tips and the joint node itself.
    import math

    rest = {r["name"]: r["points"] for r in spec["rods"]}
    for rod, end in (("rig.side", -1), ("rig.rig.1", -1), ("rig.rig.0", -1)):
        assert math.dist(shape[rod][end], rest[rod][end]) > 1e-6


def test_a_rig_a_script_just_moved_is_read_where_it_now_is(scene):
    # World matrices are stale until the scene updates: B's root was read at the origin, so
    # A's start and B's start were joined 0.1 m apart, and A's tip and B's root were not.
    a = ex.chain_rig(scene, "A", [(0, 0, 0), (0, 0, 0.1)])
    b = ex.chain_rig(scene, "B", [(0, 0, 0), (0.05, 0, 0)])
    b.location = (0, 0, 0.1)  # B's root onto A's tip
    rod_a, rod_b = bb.wire_from_bones([a, b], scene=scene)
    assert [(j.rod_a, j.end_a, j.rod_b, j.end_b) for j in scene.bendit.joints] == [(rod_a, "END", rod_b, "START")]
    spec = bb.scene_to_spec(scene, validate=False)
    assert_close(spec["rods"][1]["points"][0], [0, 0, 0.1], 1e-7)


def test_an_armature_listed_twice_gives_one_rod_per_chain(scene):
    rig = ex.chain_rig(scene, "R", [(0, 0, 0), (0.02, 0, 0), (0.04, 0, 0)])
    assert len(bb.wire_from_bones([rig, rig], scene=scene)) == 1
    assert len(scene.bendit.rods) == 1 and len(scene.bendit.joints) == 0


def test_the_rest_wire_of_a_moving_rig_the_scene_does_not_evaluate_is_refused(scene):
    # Its transform would be whatever was last computed, not the start frame's.
    rig = ex.chain_rig(scene, "R", [(0, 0, 0), (0.02, 0, 0)])
    rig.keyframe_insert("location", frame=1)
    rig.location = (0, 0.1, 0)
    rig.keyframe_insert("location", frame=10)
    bb.wire_from_bones([rig], scene=scene)
    scene.frame_set(10)
    rig.hide_viewport = True
    with pytest.raises(bb.SpecError, match="not evaluated"):
        bb.scene_to_spec(scene, validate=False)
    rig.hide_viewport = False
    assert_close(bb.scene_to_spec(scene, validate=False)["rods"][0]["points"][0], [0, 0, 0], 1e-7)
