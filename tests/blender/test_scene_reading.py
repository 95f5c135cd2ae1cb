"""What a spec reads from the scene is where the scene has it now: objects the scene does not
evaluate are refused, whatever moves them is seen, targets follow the unit scale, and
arguments of the wrong kind get a message naming them."""

from __future__ import annotations

import bpy
import example_scenes as ex
import pytest
from bendit import blender as bb
from conftest import assert_close
from mathutils import Matrix, Vector


def _rest_pose(scene: bpy.types.Scene) -> None:
    scene.bendit.poses.add().name = "rest"


@pytest.mark.parametrize("how", ["hide_viewport", "excluded", "unlinked"])
def test_a_rig_the_scene_does_not_evaluate_is_refused_not_read_where_it_was(scene, how):
    # Its world matrix stays where the depsgraph last put it: a script's move went unseen.
    rig = ex.chain_rig(scene, "rig", [(0, 0, 0), (0, 0, 0.03)])
    bb.wire_from_bones([rig])
    _rest_pose(scene)
    if how == "hide_viewport":
        rig.hide_viewport = True
    elif how == "excluded":
        hidden = bpy.data.collections.new("hidden")
        scene.collection.children.link(hidden)
        hidden.objects.link(rig)
        scene.collection.objects.unlink(rig)
        bpy.context.view_layer.layer_collection.children["hidden"].exclude = True
    else:
        scene.collection.objects.unlink(rig)
    rig.location = (0.1, 0, 0)
    expected = "not in scene" if how == "unlinked" else "not evaluated"
    with pytest.raises(ValueError, match=f"rig is {expected}"):
        bb.scene_to_spec(scene, validate=False)


def test_a_disabled_cable_anchor_is_refused(scene):
    curve = ex.poly_curve(scene, "wire", [(0, 0, 0), (0.03, 0, 0)])
    bb.wire_from_curves([curve])
    bb.add_cable(scene, "wire", 1.0, anchor_location=(0, 0, -0.01))
    _rest_pose(scene)
    anchor = scene.bendit.cables[0].anchor
    anchor.hide_viewport = True
    with pytest.raises(ValueError, match=f"{anchor.name} is not evaluated"):
        bb.scene_to_spec(scene, validate=False)


def test_a_rig_on_a_path_animated_by_its_evaluation_time_is_read_at_the_start_frame(scene):
    # Animate Path keys the curve data's eval_time, not the object: the rig still moves.
    path = ex.poly_curve(scene, "path", [(0, 0, 0), (0.1, 0, 0)])
    path.data.use_path, path.data.path_duration = True, 100
    for frame, time in ((1, 0.0), (101, 100.0)):
        path.data.eval_time = time
        path.data.keyframe_insert("eval_time", frame=frame)
    rig = ex.chain_rig(scene, "rig", [(0, 0, 0), (0, 0, 0.03)])
    rig.constraints.new("FOLLOW_PATH").target = path
    bb.wire_from_bones([rig])
    _rest_pose(scene)
    starts = []
    for frame in (1, 51):
        scene.frame_set(frame)
        starts.append(bb.scene_to_spec(scene, validate=False)["rods"][0]["points"][0])
    assert_close(starts[1], starts[0], 1e-9)
    assert scene.frame_current == 51


def test_targets_follow_a_unit_scale_set_after_they_were_taken(scene):
    # A rig drawn in millimetres (70 units), its targets taken, then Unit Scale set to 0.001:
    # the rod is read at 0.07 m, and its targets must be too, not left at 70 m.
    rig = ex.chain_rig(scene, "rig", [(0, 0, 0), (0, 0, 35), (0, 0, 70)])
    bb.wire_from_bones([rig])
    bb.targets_from_keyframes(rig, frames=[1])
    scene.unit_settings.scale_length = 0.001
    spec = bb.scene_to_spec(scene, validate=False)
    assert_close(spec["rods"][0]["points"][-1], [0, 0, 0.07], 1e-9)
    (pose,) = spec["poses"]
    assert_close(list(pose["targets"].values())[0], [0, 0, 0.07], 1e-9)


def test_a_rig_scaled_flat_is_refused_before_the_scene_changes(scene):
    rig = ex.chain_rig(scene, "rig", [(0, 0, 0), (0, 0, 0.03), (0, 0, 0.06)])
    rig.scale = (1, 1, 0)
    with pytest.raises(ValueError, match="rig: the chain from bone rig.0 has no length"):
        bb.wire_from_bones([rig])
    assert len(scene.bendit.rods) == 0 and len(scene.bendit.markers) == 0


def test_a_bone_scaled_to_no_length_is_refused_by_name_before_the_scene_changes(scene):
    # One bone along y of a rig scaled (1, 0, 1) was accepted; the spec then failed with
    # "rods[0].points[2]: duplicate of point 1", naming neither the bone nor the rig.
    rig = ex.chain_rig(scene, "rig", [(0, 0, 0), (0.03, 0, 0), (0.03, 0.02, 0), (0.06, 0.02, 0)])
    rig.scale = (1, 0, 1)
    with pytest.raises(ValueError, match="rig: bone rig.1 has no length in the scene"):
        bb.wire_from_bones([rig])
    assert len(scene.bendit.rods) == 0 and len(scene.bendit.markers) == 0


def test_arguments_of_the_wrong_kind_are_named(scene):
    rig = ex.chain_rig(scene, "rig", [(0, 0, 0), (0, 0, 0.03)])
    bb.wire_from_bones([rig])
    calls = {
        "armature must be an object of type ARMATURE": [lambda: bb.targets_from_keyframes(None, frames=[1]),
                                                        lambda: bb.targets_from_keyframes("rig", frames=[1])],
        "frames must be a list": [lambda: bb.targets_from_keyframes(rig, frames=5)],
        "frames must hold whole frame numbers from": [lambda: bb.targets_from_keyframes(rig, frames=[2 ** 40])],
        "scene must be a bpy.types.Scene": [lambda: bb.targets_from_keyframes(rig, frames=[1], scene="Scene"),
                                            lambda: bb.scene_to_spec("Scene"),
                                            lambda: bb.wire_from_bones([rig], scene="Scene")],
        "objects must be a context, an object or a list of objects": [
            lambda: bb.wire_from_bones(None), lambda: bb.wire_from_bones([None]),
            lambda: bb.wire_from_bones("rig"), lambda: bb.wire_from_curves(None)],
    }
    for message, tries in calls.items():
        for call in tries:
            with pytest.raises(ValueError, match=message):
                call()


def test_a_result_without_its_spec_is_refused_by_apply_result(scene):
    curve = ex.poly_curve(scene, "wire", [(0, 0, 0), (0.03, 0, 0)])
    bb.wire_from_curves([curve])
    result = {"bendit_result": 1, "rods": [{"name": "wire", "rest_points": [[0, 0, 0], [0.03, 0, 0]],
                                            "templates": []}]}
    with pytest.raises(ValueError, match='"spec" it came from'):
        bb.apply_result(scene, result)
    assert scene.bendit.result_json == ""


def test_a_weight_on_a_bone_is_read_where_the_rest_bone_holds_it(scene):
    # The wire is the rig's rest pose, but a mass parented to the foot bone was read where the
    # start frame's pose held it (the dino walk starts posed): s = 0.927 instead of the tip.
    rig = ex.chain_rig(scene, "leg", [(0, 0, 0.12), (0.02, 0, 0.06), (-0.01, 0, 0.01), (0.03, 0, 0.0)])
    for frame, angles in ((1, (0.3, -0.4, 0.2)), (13, (-0.3, 0.5, -0.2))):
        for i, angle in enumerate(angles):
            ex.key_rotation(rig, f"leg.{i}", frame, (0, 1, 0), angle)
    scene.frame_start, scene.frame_end = 1, 24
    bb.wire_from_bones([rig], scene=scene)
    weight = bb.add_mass(scene, (0.0, 0.0, 0.0), 0.02, name="weight")
    weight.parent, weight.parent_type, weight.parent_bone = rig, "BONE", "leg.2"
    rig.data.pose_position = "REST"  # placed at the foot's tip on the rest pose
    scene.view_layers[0].update()
    weight.matrix_world = Matrix.Translation((0.03, 0.0, 0.0))
    rig.data.pose_position = "POSE"
    scene.frame_set(5)
    spec = bb.scene_to_spec(scene, validate=False)
    (mass,) = spec["masses"]
    assert mass["s"] == pytest.approx(1.0) and mass["mass"] == pytest.approx(0.02)
    assert rig.data.pose_position == "POSE" and scene.frame_current == 5
    scene.frame_set(1)
    assert (weight.matrix_world.translation - Vector((0.03, 0, 0))).length > 0.01  # the pose moves it
