"""Wire from Bones run again after the rig changed: markers follow their bones, a changed chain
keeps its one rod, arguments and scenes are checked first, and the rest wire ignores the frame."""

from __future__ import annotations

import math
from collections.abc import Callable

import bpy
import pytest
from bendit import blender as bb
from bendit.blender import bones
from mathutils import Matrix


def _rig(scene: bpy.types.Scene, name: str, bones_: list[dict],
         location: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> bpy.types.Object:
    """An armature from ``bones_``: dicts of name, head, tail and optionally (connected) parent."""
    ob = bpy.data.objects.new(name, bpy.data.armatures.new(name))
    ob.location = location
    scene.collection.objects.link(ob)
    _edit(ob, lambda edit: [_add_bone(edit, b) for b in bones_])
    return ob


def _add_bone(edit_bones: bpy.types.bpy_prop_collection, spec: dict) -> None:
    bone = edit_bones.new(spec["name"])
    bone.head, bone.tail = spec["head"], spec["tail"]
    if "parent" in spec:
        bone.parent, bone.use_connect = edit_bones[spec["parent"]], True


def _edit(ob: bpy.types.Object, change: Callable[[bpy.types.bpy_prop_collection], object]) -> None:
    """Apply ``change`` to the armature's edit bones, as a user editing the rig would."""
    bpy.context.view_layer.objects.active = ob
    with bpy.context.temp_override(active_object=ob, object=ob):
        bpy.ops.object.mode_set(mode="EDIT")
        change(ob.data.edit_bones)
        bpy.ops.object.mode_set(mode="OBJECT")


def _markers(scene: bpy.types.Scene) -> dict[str, tuple[str, float]]:
    return {m.name: (m.rod, m.s) for m in scene.bendit.markers}


def _two_bones(scene: bpy.types.Scene) -> bpy.types.Object:
    return _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.02, 0, 0)},
                               {"name": "b", "head": (0.02, 0, 0), "tail": (0.1, 0, 0), "parent": "a"}])


def _move_a_tail(rig: bpy.types.Object) -> None:
    def change(edit: bpy.types.bpy_prop_collection) -> None:
        edit["a"].tail = (0.08, 0, 0)  # b's head follows: it is connected
    _edit(rig, change)


def test_a_joint_marker_follows_its_bone_tail_when_the_wire_is_refreshed(scene):
    rig = _two_bones(scene)
    bb.wire_from_bones([rig], markers="JOINTS")
    assert _markers(scene)["a"] == ("rig.a", pytest.approx(0.2, abs=1e-6))
    _move_a_tail(rig)
    bb.wire_from_bones([rig], markers="JOINTS")
    assert _markers(scene) == {"a": ("rig.a", pytest.approx(0.8, abs=1e-6)),
                               "b": ("rig.a", pytest.approx(1.0))}


def test_marker_spec_reads_a_bone_marker_at_its_tail_on_the_rig_as_it_is_now(scene):
    rig = _two_bones(scene)
    bb.wire_from_bones([rig], markers="JOINTS")
    _move_a_tail(rig)  # no refresh: the stored s is stale, the spec's must not be
    place = bones.marker_spec(scene.bendit, scene.bendit.markers["a"])
    assert place == {"name": "a", "rod": "rig.a", "s": pytest.approx(0.8, abs=1e-6)}
    (marker,) = [m for m in bb.scene_to_spec(scene, validate=False)["markers"] if m["name"] == "a"]
    assert marker == place  # the spec the design reads


def test_a_marker_on_a_curve_wire_keeps_the_s_it_was_given(scene):
    rig = _two_bones(scene)
    curve = bpy.data.objects.new("path", bpy.data.curves.new("path", "CURVE"))
    spline = curve.data.splines.new("POLY")
    spline.points.add(1)
    spline.points[1].co = (0.1, 0, 0, 1)
    scene.collection.objects.link(curve)
    [rod] = bb.wire_from_curves([curve])
    marker = bb.add_marker(scene, rod, 0.3, name="m", armature=rig, bone="a")
    assert bones.marker_spec(scene.bendit, scene.bendit.markers[marker])["s"] == pytest.approx(0.3)


def test_a_marker_on_a_bone_rod_must_follow_one_of_its_bones(scene):
    # A control bone off the chain had been taken, its targets off the wire, and the next Wire
    # from Bones deleted the marker and its targets without a word.
    rig = _two_bones(scene)
    _edit(rig, lambda edit: _add_bone(edit, {"name": "ctl", "head": (0.1, 0.05, 0), "tail": (0.1, 0.07, 0)}))
    rig.data.bones["ctl"].use_deform = False
    [rod] = bb.wire_from_bones([rig])
    before = [m.name for m in scene.bendit.markers]
    with pytest.raises(ValueError, match="Bone ctl of rig is on no wire .* on rod rig.a follows one of its "
                                         "bones a, b"):
        bb.add_marker(scene, rod, 0.5, name="hand", armature=rig, bone="ctl")
    assert [m.name for m in scene.bendit.markers] == before


def test_a_marker_on_a_bone_rod_is_refused_a_bone_of_another_rod_of_the_rig(scene):
    # It had been moved silently to the rod holding the bone.
    rig = _branching(scene)
    assert bb.wire_from_bones([rig]) == ["rig.a", "rig.b", "rig.c"]
    with pytest.raises(ValueError, match="Bone c of rig is on rod rig.c, not rig.b: add its marker to rod rig.c"):
        bb.add_marker(scene, "rig.b", 0.5, name="m", armature=rig, bone="c")
    assert "m" not in scene.bendit.markers
    marker = bb.add_marker(scene, "rig.c", 0.5, name="m", armature=rig, bone="c")
    assert scene.bendit.markers[marker].rod == "rig.c"


def test_a_lengthened_chain_refreshes_its_rod_instead_of_adding_a_twin(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.05, 0, 0)}])
    bb.wire_from_bones([rig])
    _edit(rig, lambda edit: _add_bone(edit, {"name": "b", "head": (0.05, 0, 0), "tail": (0.09, 0, 0),
                                             "parent": "a"}))
    assert bb.wire_from_bones([rig]) == ["rig.a"]
    settings = scene.bendit
    assert [(r.name, bones.decode_chain(r.bones), r.support) for r in settings.rods] == [
        ("rig.a", ["a", "b"], "CLAMP")]
    assert _markers(scene) == {"a": ("rig.a", pytest.approx(5 / 9, abs=1e-6)),
                               "b": ("rig.a", pytest.approx(1.0))}
    assert len(settings.joints) == 0


def _branching(scene: bpy.types.Scene) -> bpy.types.Object:
    """Bone a with children b and c off its tail: rods a, b and c joined at a's tail."""
    return _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.03, 0, 0)},
                               {"name": "b", "head": (0.03, 0, 0), "tail": (0.06, 0, 0), "parent": "a"},
                               {"name": "c", "head": (0.03, 0, 0), "tail": (0.03, 0.03, 0), "parent": "a"}])


def _remove_c(rig: bpy.types.Object) -> None:
    _edit(rig, lambda edit: edit.remove(edit["c"]))


def test_chains_merged_by_removing_a_branch_leave_one_rod_and_no_stale_joint(scene):
    rig = _branching(scene)
    assert bb.wire_from_bones([rig]) == ["rig.a", "rig.b", "rig.c"]
    _remove_c(rig)
    assert bb.wire_from_bones([rig]) == ["rig.a"]
    settings = scene.bendit
    assert [bones.decode_chain(r.bones) for r in settings.rods] == [["a", "b"]]
    assert len(settings.joints) == 0
    assert _markers(scene)["b"] == ("rig.a", pytest.approx(1.0))
    assert settings.rods["rig.a"].support == "CLAMP"


def test_a_cable_on_a_chain_a_refresh_splits_stays_where_it_was(scene):
    # Bones a and b one rod with a cable on b's tip; a branch c off a's tail splits the chain.
    # The cable had kept rod a at s = 1: its attachment had moved from b's tip to the hub.
    rig = _branching(scene)
    _remove_c(rig)
    (rod,) = bb.wire_from_bones([rig])
    name = bb.add_cable(scene, rod, 1.0, guides=[(rod, 0.25), (rod, 0.75)])
    _edit(rig, lambda edit: _add_bone(edit, {"name": "c", "head": (0.03, 0, 0), "tail": (0.03, 0.03, 0),
                                             "parent": "a"}))
    assert bb.wire_from_bones([rig]) == ["rig.a", "rig.b", "rig.c"]
    cable = scene.bendit.cables[name]
    assert (cable.rod, cable.s) == ("rig.b", pytest.approx(1.0))
    assert [(g.rod, g.s) for g in cable.guides] == [("rig.a", pytest.approx(0.5)), ("rig.b", pytest.approx(0.5))]


def test_a_rod_with_a_cable_is_not_dropped_by_a_refresh(scene):
    rig = _branching(scene)
    bb.wire_from_bones([rig])
    bb.add_cable(scene, "rig.b", 1.0)
    _remove_c(rig)
    before = [(r.name, r.bones) for r in scene.bendit.rods], len(scene.bendit.joints)
    with pytest.raises(ValueError, match=r"rig\.b.*cable"):
        bb.wire_from_bones([rig])
    assert ([(r.name, r.bones) for r in scene.bendit.rods], len(scene.bendit.joints)) == before


def test_wire_from_bones_adds_to_the_scene_given_and_refuses_another_scenes_armature(scene):
    other = bpy.data.scenes.new("other")
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.05, 0, 0)}])
    other.collection.objects.link(rig)
    scene.collection.objects.unlink(rig)  # now in the other scene only
    with pytest.raises(ValueError, match="rig not in scene"):
        bb.wire_from_bones([rig])
    assert len(scene.bendit.rods) == 0
    assert bb.wire_from_bones([rig], scene=other) == ["rig.a"]
    assert [r.name for r in other.bendit.rods] == ["rig.a"] and len(scene.bendit.rods) == 0


@pytest.mark.parametrize(("argument", "value", "allowed"), [
    ("markers", "tip", "TIP, JOINTS, NONE"), ("support", "clamp", "CLAMP, PIN, NONE"),
    ("segment_length_mm", 0.0, "from 0.01 to 1000"), ("segment_length_mm", -3.0, "from 0.01 to 1000"),
    ("segment_length_mm", math.nan, "from 0.01 to 1000"), ("segment_length_mm", 1e40, "from 0.01 to 1000"),
    ("segment_length_mm", "2", "from 0.01 to 1000"), ("segment_length_mm", None, "from 0.01 to 1000"),
    ("segment_length_mm", True, "from 0.01 to 1000")])
def test_a_bad_argument_is_refused_by_name_before_the_scene_changes(scene, argument, value, allowed):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.05, 0, 0)}])
    with pytest.raises(ValueError, match=f"{argument} must be .*{allowed}"):
        bb.wire_from_bones([rig], **{argument: value})
    assert (len(scene.bendit.rods), len(scene.bendit.markers)) == (0, 0)


def _bone_parented(scene: bpy.types.Scene, rig: bpy.types.Object) -> None:
    driver = _rig(scene, "driver", [{"name": "arm", "head": (0, 0, 0), "tail": (0, 0, 0.1)}])
    for frame, angle in ((1, 0.0), (20, 1.0)):
        driver.pose.bones["arm"].rotation_mode = "XYZ"
        driver.pose.bones["arm"].rotation_euler = (0.0, angle, 0.0)
        driver.pose.bones["arm"].keyframe_insert("rotation_euler", frame=frame)
    rig.parent, rig.parent_type, rig.parent_bone = driver, "BONE", "arm"


def _child_of(scene: bpy.types.Scene, rig: bpy.types.Object) -> None:
    mover = bpy.data.objects.new("mover", None)
    scene.collection.objects.link(mover)
    for frame, x in ((1, 0.0), (20, 0.3)):
        mover.location = (x, 0.0, 0.0)
        mover.keyframe_insert("location", frame=frame)
    constraint = rig.constraints.new("CHILD_OF")
    constraint.target, constraint.set_inverse_pending = mover, False
    constraint.inverse_matrix = Matrix.Identity(4)


def _nla_only(_scene: bpy.types.Scene, rig: bpy.types.Object) -> None:
    for frame, x in ((1, 0.0), (20, 0.5)):
        rig.location = (x, 0.0, 0.0)
        rig.keyframe_insert("location", frame=frame)
    anim = rig.animation_data
    anim.nla_tracks.new().strips.new("walk", 1, anim.action)
    anim.action = None  # the strip alone plays it


@pytest.mark.parametrize("animate", [_bone_parented, _child_of, _nla_only])
def test_the_rest_wire_does_not_depend_on_the_frame_shown(scene, animate):
    scene.frame_start, scene.frame_end = 1, 20
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.05, 0, 0)}])
    animate(scene, rig)
    bb.wire_from_bones([rig])
    scene.bendit.poses.add().name = "rest"
    wires = {}
    for frame in (1, 15):
        scene.frame_set(frame)
        wires[frame] = [c for p in bb.scene_to_spec(scene, validate=False)["rods"][0]["points"] for c in p]
    assert wires[15] == pytest.approx(wires[1], abs=1e-9)
    assert scene.frame_current == 15


def test_a_rig_in_edit_mode_is_refused_by_name_since_its_bones_are_not_yet_stored(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.05, 0, 0)}])
    bpy.context.view_layer.objects.active = rig
    with bpy.context.temp_override(active_object=rig, object=rig):
        bpy.ops.object.mode_set(mode="EDIT")
        rig.data.edit_bones["a"].tail = (0.1, 0, 0)  # not in rig.data.bones until edit mode ends
        with pytest.raises(ValueError, match="rig in edit mode: leave edit mode first"):
            bb.wire_from_bones([rig])
        bpy.ops.object.mode_set(mode="OBJECT")
    assert len(scene.bendit.rods) == 0
    bb.wire_from_bones([rig])
    assert bb.scene_to_spec(scene, validate=False)["rods"][0]["points"][-1] == pytest.approx([0.1, 0, 0])
    with bpy.context.temp_override(active_object=rig, object=rig):  # and a spec is not made of it either
        bpy.ops.object.mode_set(mode="EDIT")
        with pytest.raises(bb.SpecError, match="rig is in edit mode; leave edit mode first"):
            bb.scene_to_spec(scene, validate=False)
        bpy.ops.object.mode_set(mode="OBJECT")


def test_an_empty_bone_list_is_refused_rather_than_making_nothing(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.05, 0, 0)}])
    with pytest.raises(ValueError, match="bones is empty"):
        bb.wire_from_bones([rig], bones=[])
    assert len(scene.bendit.rods) == 0


def test_a_chain_cut_short_drops_the_markers_of_the_bones_it_no_longer_holds(scene):
    rig = _rig(scene, "rig", [{"name": "a", "head": (0, 0, 0), "tail": (0.03, 0, 0)},
                              {"name": "b", "head": (0.03, 0, 0), "tail": (0.06, 0, 0), "parent": "a"},
                              {"name": "c", "head": (0.06, 0, 0), "tail": (0.09, 0, 0), "parent": "b"}])
    bb.wire_from_bones([rig])
    assert [m.bone for m in scene.bendit.markers] == ["c"]
    bb.wire_from_bones([rig], bones=["a", "b"])  # c's tail is off the wire now
    assert [(m.bone, m.rod, m.s) for m in scene.bendit.markers] == [("b", "rig.a", 1.0)]
