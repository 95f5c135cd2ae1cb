"""Taking back a wire, a marker, a pose or a guide: what depends on it goes too, nothing else."""

from __future__ import annotations

import json

import bpy
import example_scenes as ex
import pytest
from bendit import blender as bb

MM = 1e-3


def test_a_wire_whose_rig_was_deleted_can_be_removed_and_made_again(scene):
    # Deleting the rig left a rod that no function, operator or button could remove: every spec,
    # simulate and design of the scene failed on it for good.
    rig = ex.chain_rig(scene, "arm", [(0, 0, 0), (40 * MM, 0, 0), (70 * MM, 0, 0)])
    (old,) = bb.wire_from_bones([rig], scene=scene)
    bpy.data.objects.remove(rig)
    with pytest.raises(bb.SpecError, match=f"Rod {old}: its armature is gone.*remove_rod"):
        bb.scene_to_spec(scene, validate=False)
    bb.remove_rod(scene, old)
    rig = ex.chain_rig(scene, "arm", [(0, 0, 0), (40 * MM, 0, 0), (70 * MM, 0, 0)])
    (new,) = bb.wire_from_bones([rig], scene=scene)
    spec = bb.scene_to_spec(scene, validate=False)
    assert [r["name"] for r in spec["rods"]] == [new]
    assert [m["rod"] for m in spec["markers"]] == [new]  # the old rod's tip marker went with it


def test_a_wire_made_after_the_last_was_removed_is_the_one_picked(scene):
    """Removing the only wire leaves the list pointing at none (-1): a new Wire from Bones or
    from Curves left it there, and Add Cable, Guide and Marker asked to pick a wire (UI audit)."""
    rig = ex.chain_rig(scene, "arm", [(0, 0, 0), (40 * MM, 0, 0), (70 * MM, 0, 0)])
    (first,) = bb.wire_from_bones([rig], scene=scene)
    bb.remove_rod(scene, first)
    assert scene.bendit.rod_index == -1
    (again,) = bb.wire_from_bones([rig], scene=scene)
    assert scene.bendit.rods[scene.bendit.rod_index].name == again
    curve = bpy.data.curves.new("path", "CURVE")
    spline = curve.splines.new("POLY")
    spline.points.add(1)
    spline.points[1].co = (0.05, 0.0, 0.0, 1.0)
    ob = bpy.data.objects.new("path", curve)
    scene.collection.objects.link(ob)
    (wire,) = bb.wire_from_curves([ob], scene=scene)
    assert scene.bendit.rods[scene.bendit.rod_index].name == again  # a picked wire stays picked
    bb.remove_rod(scene, again)
    bb.remove_rod(scene, wire)
    (wire,) = bb.wire_from_curves([ob], scene=scene)
    assert scene.bendit.rods[scene.bendit.rod_index].name == wire


def test_removing_a_wire_takes_its_markers_targets_and_joints_and_refuses_one_with_a_cable():
    finger = ex.finger()
    settings = finger.bendit
    rod = settings.rods[0].name
    with pytest.raises(ValueError, match=f"Rod {rod} carries cable flexor"):
        bb.remove_rod(finger, rod)
    assert len(settings.rods) == 1 and len(settings.cables) == 1  # refused: nothing changed
    other = bb.wire_from_curves([ex.poly_curve(finger, "tail", [(0, 0, 0), (0, 0, -50 * MM)])],
                                scene=finger)[0]
    settings.joints.add().rod_a, settings.joints[-1].rod_b = rod, other
    bb.add_marker(finger, other, 1.0, name="tail_tip")
    for pose in settings.poses:
        pose.targets.add().name = "tail_tip"
    settings.result_json = json.dumps({"bendit_result": 1, "rods": [{"name": rod}, {"name": other}]})
    settings.templates.add().rod = other
    bb.remove_rod(finger, other)
    assert settings.result_json == "" and len(settings.templates) == 0  # the stale result goes too
    assert [r.name for r in settings.rods] == [rod]
    assert "tail_tip" not in settings.markers and len(settings.joints) == 0
    assert all("tail_tip" not in p.targets and len(p.targets) == 1 for p in settings.poses)
    with pytest.raises(ValueError, match=f"No rod named {other}"):
        bb.remove_rod(finger, other)


def test_removing_a_marker_or_a_pose_leaves_the_rest():
    finger = ex.finger()
    settings = finger.bendit
    poses = [p.name for p in settings.poses]
    marker = settings.markers[0].name
    bb.remove_pose(finger, poses[1])
    assert [p.name for p in settings.poses] == [poses[0], *poses[2:]]
    bb.add_marker(finger, settings.rods[0].name, 0.5, name="knuckle")
    bb.remove_marker(finger, marker)
    assert [m.name for m in settings.markers] == ["knuckle"]
    assert all(len(p.targets) == 0 for p in settings.poses)
    for call, message in [(lambda: bb.remove_marker(finger, marker), f"No marker named {marker}"),
                          (lambda: bb.remove_pose(finger, ""), "name: must be a non-empty name")]:
        with pytest.raises(ValueError, match=message):
            call()


def test_removing_a_guide_keeps_the_others_in_order():
    finger = ex.finger()
    guides = finger.bendit.cables["flexor"].guides
    assert [round(g.s, 2) for g in guides] == [0.3, 0.6]
    for index in (2, -1, True, "0"):
        with pytest.raises(ValueError, match="index must be a guide of cable flexor, from 0 to 1"):
            bb.remove_guide(finger, "flexor", index)
    bb.remove_guide(finger, "flexor", 0)
    assert [round(g.s, 2) for g in guides] == [0.6]
    assert bb.scene_to_spec(finger)["cables"][0]["guides"][0]["s"] == pytest.approx(0.6)


def test_the_remove_buttons_remove_the_active_item_and_undo_brings_it_back():
    scene = ex.finger()
    settings = scene.bendit
    bpy.ops.ed.undo_push(message="before")
    before = bb.scene_to_spec(scene)
    settings.pose_index = 0
    assert bpy.ops.bendit.remove_pose() == {"FINISHED"}
    settings.cable_index, settings.cables[0].guide_index = 0, 1
    assert bpy.ops.bendit.remove_guide() == {"FINISHED"}
    settings.marker_index = 0
    assert bpy.ops.bendit.remove_marker() == {"FINISHED"}
    settings.rod_index = 0
    with pytest.raises(RuntimeError, match="carries cable flexor"):  # bpy.ops raises what it reports
        bpy.ops.bendit.remove_rod()
    assert len(settings.poses) == 3 and len(settings.cables[0].guides) == 1 and len(settings.markers) == 0
    bpy.ops.ed.undo_push(message="removed")
    bpy.ops.ed.undo()
    assert bb.scene_to_spec(bpy.context.scene) == before
