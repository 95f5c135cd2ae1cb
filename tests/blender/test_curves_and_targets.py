"""Curves become rods; keyframes and trajectories become target poses."""

from __future__ import annotations

import bpy
import example_scenes as ex
import numpy as np
import pytest
from bendit import blender as bb
from bendit.blender import compat, targets
from bendit.spec import validate_spec
from conftest import assert_close
from mathutils import Matrix, Vector

POINTS = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0625), (0.03125, 0.0, 0.09375), (0.0625, 0.015625, 0.109375)]


def test_poly_curve_points_are_world_points_in_metres(scene):
    ob = ex.poly_curve(scene, "wire", POINTS)
    ob.location, ob.scale = (0.5, 0.25, -0.125), (2.0, 2.0, 2.0)
    (rod,) = bb.wire_from_curves([ob], segment_length_mm=1.5)
    spec = bb.scene_to_spec(scene, validate=False)
    assert spec["rods"][0]["name"] == rod
    assert spec["rods"][0]["segment_length"] == pytest.approx(1.5e-3)
    expected = [[0.5 + 2 * x, 0.25 + 2 * y, -0.125 + 2 * z] for x, y, z in POINTS]
    assert_close(spec["rods"][0]["points"], expected, 1e-9)


def test_bezier_spline_is_sampled_at_its_resolution(scene):
    cu = bpy.data.curves.new("bz", "CURVE")
    spline = cu.splines.new("BEZIER")
    spline.bezier_points.add(1)
    spline.resolution_u = 6
    for bp, co in zip(spline.bezier_points, [(0, 0, 0), (0.125, 0, 0)], strict=True):
        bp.co, bp.handle_left_type, bp.handle_right_type = co, "VECTOR", "VECTOR"
    ob = bpy.data.objects.new("bz", cu)
    scene.collection.objects.link(ob)
    bb.wire_from_curves([ob])
    points = bb.scene_to_spec(scene, validate=False)["rods"][0]["points"]
    assert len(points) == 7
    assert_close([points[0], points[-1]], [[0, 0, 0], [0.125, 0, 0]], 1e-9)
    assert_close([p[1:] for p in points], [[0, 0]] * 7, 1e-9)


def test_nurbs_and_non_curves_are_refused(scene):
    cu = bpy.data.curves.new("nu", "CURVE")
    cu.splines.new("NURBS").points.add(3)
    ob = bpy.data.objects.new("nu", cu)
    scene.collection.objects.link(ob)
    with pytest.raises(ValueError, match="convert the NURBS"):
        bb.wire_from_curves([ob])
    with pytest.raises(ValueError, match="Select a curve"):
        bb.wire_from_curves([bpy.data.objects.new("e", None)])
    assert len(scene.bendit.rods) == 0


def test_a_repeated_point_is_dropped_and_a_spline_without_length_refused(scene):
    doubled = ex.poly_curve(scene, "doubled", [POINTS[0], POINTS[1], POINTS[1], POINTS[2]])
    bb.wire_from_curves([doubled])
    spec = bb.scene_to_spec(scene, validate=False)
    assert not [p for p in validate_spec(spec) if p.startswith("rods")]  # no zero-length segment
    assert_close(spec["rods"][0]["points"], POINTS[:3], 1e-9)
    flat = ex.poly_curve(scene, "flat", [POINTS[1], POINTS[1]])
    with pytest.raises(ValueError, match="flat: spline 0 has zero length"):
        bb.wire_from_curves([flat])
    empty = bpy.data.objects.new("empty", bpy.data.curves.new("empty", "CURVE"))
    scene.collection.objects.link(empty)
    with pytest.raises(ValueError, match="empty has no splines"):
        bb.wire_from_curves([empty])
    assert [r.name for r in scene.bendit.rods] == ["doubled"]


def _rigid_tip(rig: bpy.types.Object, angle: float) -> Vector:
    """Tip of the chain after turning the whole chain rigidly about its root's head by +y."""
    bones = rig.data.bones
    head = rig.matrix_world @ bones["finger.0"].head_local
    tip = rig.matrix_world @ bones["finger.2"].tail_local
    return head + Matrix.Rotation(angle, 3, "Y") @ (tip - head)


def _keyed_finger(scene: bpy.types.Scene) -> bpy.types.Object:
    rig = ex.chain_rig(scene, "finger", [(0, 0, 0), (0.045, 0, 0), (0.075, 0, 0), (0.1, 0, 0)])
    for frame, angle in ((1, 0.0), (12, 0.5), (25, 1.0)):
        ex.key_rotation(rig, "finger.0", frame, (0, 1, 0), angle)
    bb.wire_from_bones([rig])
    return rig


@pytest.mark.parametrize("slotted", [True, False])
def test_keyframe_targets_are_evaluated_bone_tails(scene, monkeypatch, slotted):
    if slotted and not compat.HAS_SLOTTED_ACTIONS:
        pytest.skip(f"Blender {bpy.app.version_string} has no slotted actions")
    if not slotted and compat.VERSION >= (5, 0, 0):
        pytest.skip("Blender 5.0 removed Action.fcurves (the pre-4.4 path)")
    monkeypatch.setattr(compat, "HAS_SLOTTED_ACTIONS", slotted)
    rig = _keyed_finger(scene)
    scene.frame_set(7)
    names = bb.targets_from_keyframes(rig, scene=scene)
    assert names == ["finger.f1", "finger.f12", "finger.f25"]
    assert scene.frame_current == 7
    for name, angle in zip(names, (0.0, 0.5, 1.0), strict=True):
        target = scene.bendit.poses[name].targets["finger.2"].position
        assert_close(target, _rigid_tip(rig, angle), 1e-6)  # float32 pose matrices


def test_constraints_are_applied_to_targets(scene):
    rig = _keyed_finger(scene)
    limit = rig.pose.bones["finger.0"].constraints.new("LIMIT_ROTATION")
    axis = rig.data.bones["finger.0"].matrix_local.to_3x3().transposed() @ Vector((0, 1, 0))
    (i,) = [k for k in range(3) if abs(abs(axis[k]) - 1.0) < 1e-6]  # world +y in bone space
    name = "xyz"[i]
    setattr(limit, f"use_limit_{name}", True)
    setattr(limit, f"min_{name}", -0.3)
    setattr(limit, f"max_{name}", 0.3)
    limit.owner_space = "LOCAL"
    bb.targets_from_keyframes(rig, frames=[25], scene=scene)
    target = scene.bendit.poses["finger.f25"].targets["finger.2"].position
    assert_close(target, _rigid_tip(rig, 0.3), 1e-6)


def test_chosen_frames_and_missing_inputs(scene):
    rig = _keyed_finger(scene)
    assert bb.targets_from_keyframes(rig, frames=[5, 3, 5], scene=scene) == \
        ["finger.f3", "finger.f5"]
    bare = ex.chain_rig(scene, "bare", [(0, 0, 0), (0.01, 0, 0)])
    with pytest.raises(ValueError, match="no keyframes"):
        bb.targets_from_keyframes(bare, scene=scene)
    with pytest.raises(ValueError, match="No marker follows"):
        bb.targets_from_keyframes(bare, frames=[1], scene=scene)


def test_whole_float_frames_are_frames_and_other_values_are_refused_by_name(scene):
    rig = _keyed_finger(scene)
    assert bb.targets_from_keyframes(rig, frames=[12.0, 1], scene=scene) == ["finger.f1", "finger.f12"]
    for bad in (2.5, "3", True, float("nan")):
        with pytest.raises(ValueError, match="frames must hold whole frame numbers"):
            bb.targets_from_keyframes(rig, frames=[1, bad], scene=scene)
    assert sorted(p.name for p in scene.bendit.poses) == ["finger.f1", "finger.f12"]


def test_a_pose_whose_keys_were_deleted_goes_when_the_targets_are_taken_again(scene):
    rig = _keyed_finger(scene)
    bb.targets_from_keyframes(rig, scene=scene)
    bb.targets_from_keyframes(rig, frames=[30], scene=scene)  # chosen by hand: kept till a keyed run
    for fc in compat.fcurves_of(rig):
        for key in [k for k in fc.keyframe_points if k.co[0] == 25]:
            fc.keyframe_points.remove(key)
    other = ex.chain_rig(scene, "other", [(0, 0.1, 0), (0.05, 0.1, 0)])
    ex.key_rotation(other, "other.0", 25, (0, 1, 0), 0.2)
    bb.wire_from_bones([other])
    bb.targets_from_keyframes(other, scene=scene)
    assert bb.targets_from_keyframes(rig, scene=scene) == ["finger.f1", "finger.f12"]
    assert sorted(p.name for p in scene.bendit.poses) == ["finger.f1", "finger.f12", "other.f25"]


def test_keyed_frames_reads_the_assigned_slot_only(scene):
    rig = _keyed_finger(scene)
    other = ex.chain_rig(scene, "other", [(0, 0, 0), (0.01, 0, 0)])
    ex.key_rotation(other, "other.0", 40, (0, 1, 0), 0.2)
    assert targets.keyed_frames(rig) == [1, 12, 25]
    assert targets.keyed_frames(other) == [40]


def _rig_on_a_strip(scene: bpy.types.Scene, keys: list[tuple[int, float]], start: int) -> tuple:
    """A rig whose keyed action plays only from an NLA strip starting at ``start``: (rig, strip)."""
    rig = ex.chain_rig(scene, "nla", [(0, 0, 0), (0.01, 0, 0)])
    for frame, angle in keys:
        ex.key_rotation(rig, "nla.0", frame, (0, 1, 0), angle)
    anim = rig.animation_data
    track = anim.nla_tracks.new()
    strip = track.strips.new("walk", start, anim.action)
    anim.action = None
    anim.nla_tracks.active = track
    return rig, strip


def test_keyed_frames_of_a_rig_played_from_an_nla_strip(scene):
    # An NLA-only rig gave "no keyframes": the keys of its strips count, at the scene frames
    # the strip plays them (start 20, twice as slow, two repeats).
    rig, strip = _rig_on_a_strip(scene, [(1, 0.0), (5, 0.2), (9, 0.0)], 20)
    strip.scale, strip.repeat = 2.0, 2.0
    assert targets.keyed_frames(rig) == [20, 28, 36, 44, 52]


def test_nla_tweak_mode_counts_the_tweaked_actions_keys_where_its_strip_plays_them(scene):
    rig, strip = _rig_on_a_strip(scene, [(1, 0.0), (6, 0.5), (11, 1.0)], 101)
    strip.select = True
    rig.animation_data.use_tweak_mode = True  # Tab in the NLA editor: the strip's action is assigned
    assert targets.keyed_frames(rig) == [101, 106, 111]


def test_keys_between_frames_count_for_the_nearest_frame_halves_up(scene):
    rig = ex.chain_rig(scene, "sub", [(0, 0, 0), (0.01, 0, 0)])
    for frame in (2.5, 3.5, 7.4, 9.6):
        ex.key_rotation(rig, "sub.0", frame, (0, 1, 0), 0.1)
    assert targets.keyed_frames(rig) == [3, 4, 7, 10]


def test_trajectory_poses_walk_the_curve_at_equal_spacing(scene):
    wire = ex.poly_curve(scene, "lamp", POINTS)
    (rod,) = bb.wire_from_curves([wire])
    marker = bb.add_marker(scene, rod, 1.0, name="bulb")
    path = ex.poly_curve(scene, "path", [(0, 0, 0), (0.25, 0, 0), (0.25, 0.25, 0)])
    path.location = (0.0, 0.0, 0.5)
    scene.frame_start = 3
    names = bb.targets_from_trajectory(path, marker, 5, scene=scene)
    got = [scene.bendit.poses[n].targets["bulb"].position for n in names]
    assert_close(got, [[0, 0, .5], [.125, 0, .5], [.25, 0, .5], [.25, .125, .5],
                       [.25, .25, .5]], 1e-9)
    assert [scene.bendit.poses[n].frame for n in names] == [3, 4, 5, 6, 7]
    with pytest.raises(ValueError, match="No marker named nope"):
        bb.targets_from_trajectory(path, "nope", 3, scene=scene)


def _curve(scene: bpy.types.Scene, name: str, kind: str, points: list, cyclic: bool = False) -> bpy.types.Object:
    cu = bpy.data.curves.new(name, "CURVE")
    cu.dimensions = "3D"
    spline = cu.splines.new(kind)
    if kind == "BEZIER":
        spline.bezier_points.add(len(points) - 1)
        for bp, co in zip(spline.bezier_points, points, strict=True):
            bp.co, bp.handle_left_type, bp.handle_right_type = co, "AUTO", "AUTO"
    else:
        spline.points.add(len(points) - 1)
        for p, co in zip(spline.points, points, strict=True):
            p.co = (*co, 1.0)
    spline.use_cyclic_u = cyclic
    ob = bpy.data.objects.new(name, cu)
    scene.collection.objects.link(ob)
    ob.select_set(True)
    return ob


def test_a_trajectory_run_again_with_fewer_poses_leaves_none_of_the_old_spacing(scene):
    wire = ex.poly_curve(scene, "lamp", POINTS)
    (rod,) = bb.wire_from_curves([wire])
    marker = bb.add_marker(scene, rod, 1.0, name="bulb")
    path = ex.poly_curve(scene, "path", [(0, 0, 0), (0.25, 0, 0)])
    keyed = scene.bendit.poses.add()
    keyed.name, keyed.frame = "path.keyed", 50  # not a sample of this curve: it stays
    bb.targets_from_trajectory(path, marker, 6, scene=scene)
    names = bb.targets_from_trajectory(path, marker, 3, scene=scene)
    assert sorted(p.name for p in scene.bendit.poses) == sorted([*names, "path.keyed"])
    got = [scene.bendit.poses[n].targets["bulb"].position[0] for n in names]
    assert_close(got, [0.0, 0.125, 0.25], 1e-8)


def test_a_closed_poly_trajectory_walks_its_closing_segment_too(scene):
    # A cyclic Bezier path closed; a cyclic POLY one stopped at its last point.
    wire = ex.poly_curve(scene, "lamp", POINTS)
    (rod,) = bb.wire_from_curves([wire])
    marker = bb.add_marker(scene, rod, 1.0, name="bulb")
    loop = _curve(scene, "loop", "POLY", [(0, 0, 0), (0.1, 0, 0), (0.1, 0.1, 0), (0, 0.1, 0)], cyclic=True)
    names = bb.targets_from_trajectory(loop, marker, 5, scene=scene)
    got = [scene.bendit.poses[n].targets["bulb"].position for n in names]
    assert_close(got, [[0, 0, 0], [.1, 0, 0], [.1, .1, 0], [0, .1, 0], [0, 0, 0]], 1e-8)  # float32 points


def test_wire_from_curves_checks_its_scene_and_arguments_before_adding_anything(scene):
    other = bpy.data.scenes.new("other")
    wire = ex.poly_curve(other, "elsewhere", POINTS)
    with pytest.raises(ValueError, match="elsewhere not in scene"):  # its rod went into this scene
        bb.wire_from_curves([wire], scene=scene)
    assert bb.wire_from_curves([wire], scene=other) == ["elsewhere"] and len(scene.bendit.rods) == 0
    here = ex.poly_curve(scene, "here", POINTS)
    for kwargs, message in [({"support": "clamp"}, "support must be one of"),
                            ({"segment_length_mm": 0.0}, "segment_length_mm must be a number from 0.01"),
                            ({"segment_length_mm": "2"}, "segment_length_mm must be a number from 0.01")]:
        with pytest.raises(ValueError, match=message):
            bb.wire_from_curves([here], **kwargs)
    assert len(scene.bendit.rods) == 0


def test_an_unsupported_curve_anywhere_in_the_selection_adds_no_rod(scene):
    good = _curve(scene, "A_poly", "POLY", POINTS)
    bad = _curve(scene, "B_nurbs", "NURBS", POINTS)
    with pytest.raises(ValueError, match="B_nurbs: convert the NURBS"):
        bb.wire_from_curves([good, bad])
    assert len(scene.bendit.rods) == 0
    with pytest.raises(RuntimeError, match="convert the NURBS"):  # the operator, on the selection
        bpy.ops.bendit.wire_from_curves()
    assert len(scene.bendit.rods) == 0


@pytest.mark.parametrize("kind", ["POLY", "BEZIER"])
def test_cyclic_splines_are_refused_not_silently_opened(scene, kind):
    loop = _curve(scene, "loop", kind, POINTS, cyclic=True)
    with pytest.raises(ValueError, match="loop: spline 0 is cyclic"):
        bb.wire_from_curves([loop])
    assert len(scene.bendit.rods) == 0
    loop.data.splines[0].use_cyclic_u = False
    (rod,) = bb.wire_from_curves([loop])
    loop.data.splines[0].use_cyclic_u = True  # closed after the wire was made
    with pytest.raises(ValueError, match="cyclic"):
        bb.scene_to_spec(scene, validate=False)


def test_wire_from_curves_again_refreshes_its_rods_instead_of_adding_twins(scene):
    multi = ex.poly_curve(scene, "Multi", POINTS)
    second = multi.data.splines.new("POLY")
    second.points.add(1)
    second.points[1].co = (0.0, 0.125, 0.0, 1.0)
    first = bb.wire_from_curves([multi], segment_length_mm=2.0)
    assert first == ["Multi.0", "Multi.1"]
    bb.add_marker(scene, "Multi.1", 1.0, name="tip")
    again = bb.wire_from_curves([multi], segment_length_mm=1.0, support="PIN")
    assert again == first and [r.name for r in scene.bendit.rods] == first
    # Both splines start at one point: joined there, the second hangs on the first's support.
    assert [(r.segment_length_mm, r.support) for r in scene.bendit.rods] == [(1.0, "PIN"), (1.0, "NONE")]
    assert scene.bendit.markers["tip"].rod == "Multi.1"


def test_an_animated_curve_gives_the_rest_shape_of_the_start_frame(scene):
    ob = ex.poly_curve(scene, "arm", POINTS)
    ob.keyframe_insert("location", frame=1)
    ob.location = (0.0, 0.0, 0.25)
    ob.keyframe_insert("location", frame=20)
    bb.wire_from_curves([ob])
    scene.frame_set(20)
    assert_close(bb.scene_to_spec(scene, validate=False)["rods"][0]["points"], POINTS, 1e-9)
    assert scene.frame_current == 20


def test_a_curve_with_keyed_points_gives_the_rest_shape_of_the_start_frame(scene):
    ob = ex.poly_curve(scene, "keyed", POINTS)
    tip = ob.data.splines[0].points[-1]
    tip.keyframe_insert("co", frame=1)
    tip.co = (0.0, 0.0, 0.25, 1.0)
    tip.keyframe_insert("co", frame=20)
    bb.wire_from_curves([ob])
    scene.frame_set(20)
    assert_close(bb.scene_to_spec(scene, validate=False)["rods"][0]["points"], POINTS, 1e-6)
    assert scene.frame_current == 20


def test_trajectory_poses_skip_frames_other_poses_hold(scene):
    rig = _keyed_finger(scene)  # keyframe poses at frames 1, 12, 25
    bb.targets_from_keyframes(rig, scene=scene)
    path = ex.poly_curve(scene, "path", [(0, 0, 0), (0.25, 0, 0)])
    scene.frame_start = 11
    names = bb.targets_from_trajectory(path, "finger.2", 3, scene=scene)
    assert [scene.bendit.poses[n].frame for n in names] == [11, 13, 14]
    again = bb.targets_from_trajectory(path, "finger.2", 3, scene=scene)  # its own frames reused
    assert [scene.bendit.poses[n].frame for n in again] == [11, 13, 14]
    frames = [p.frame for p in scene.bendit.poses]
    assert len(frames) == len(set(frames))


def _rig_in_second_scene(scene: bpy.types.Scene) -> tuple[bpy.types.Object, bpy.types.Scene]:
    """The keyed finger linked into a second scene whose marker follows its tip."""
    rig = _keyed_finger(scene)
    other = bpy.data.scenes.new("other")
    other.collection.objects.link(rig)
    marker = other.bendit.markers.add()
    marker.name, marker.rod, marker.armature, marker.bone = "tip", "finger.finger.0", rig, "finger.2"
    scene.frame_set(7)  # the window's scene shows another pose than any key
    return rig, other


def test_keyframe_targets_are_evaluated_in_the_given_scene(scene):
    rig, other = _rig_in_second_scene(scene)
    names = bb.targets_from_keyframes(rig, scene=other)
    for name, angle in zip(names, (0.0, 0.5, 1.0), strict=True):
        assert_close(other.bendit.poses[name].targets["tip"].position, _rigid_tip(rig, angle), 1e-6)
    assert scene.frame_current == 7


def test_servo_frames_are_evaluated_in_the_given_scene(scene):
    from bendit.blender import exports

    rig, other = _rig_in_second_scene(scene)
    other.frame_start, other.frame_end = 1, 25
    frames = {f["frame"]: f["targets"]["tip"] for f in exports.servo_frames(other)["frames"]}
    assert_close([frames[1], frames[25]], [_rigid_tip(rig, 0.0), _rigid_tip(rig, 1.0)], 1e-6)


def test_servo_frames_carry_curve_markers_targets_along_with_the_rigs(scene):
    # With a marker on a bone, every frame had only the rig's markers: the trajectory of the
    # tail's marker was dropped, and the servo file let its cable go.
    from bendit.blender import exports

    rig = ex.chain_rig(scene, "f", [(0, 0, 0), (0.04, 0, 0)])
    ex.key_rotation(rig, "f.0", 1, (0, 1, 0), 0.0)
    ex.key_rotation(rig, "f.0", 9, (0, 1, 0), 0.5)
    scene.frame_start, scene.frame_end = 1, 12
    bb.wire_from_bones([rig], scene=scene)
    bb.targets_from_keyframes(rig, scene=scene)
    (tail,) = bb.wire_from_curves([ex.poly_curve(scene, "tail", [(0, 0.1, 0), (0.06, 0.1, 0)])], scene=scene)
    tip = bb.add_marker(scene, tail, 1.0, name="tailtip")
    path = ex.poly_curve(scene, "path", [(0.06, 0.1, 0), (0.06, 0.1, 0.02)])
    for name, frame in zip(bb.targets_from_trajectory(path, tip, 3, scene=scene), (3, 7, 10), strict=True):
        scene.bendit.poses[name].frame = frame  # spread over the rig's animation
    track = sorted((p.frame, list(p.targets[tip].position)) for p in scene.bendit.poses if tip in p.targets)
    frames = {f["frame"]: f["targets"] for f in exports.servo_frames(scene)["frames"]}
    assert sorted(frames) == list(range(1, 13)) and all({"f.0", tip} <= set(t) for t in frames.values())
    (_, p3), (_, p7), (_, p10) = track
    assert_close([frames[3][tip], frames[7][tip], frames[10][tip]], [p3, p7, p10], 1e-9)
    assert_close(frames[5][tip], np.add(p3, p7) / 2, 1e-9)  # between its poses, on the way
    assert_close([frames[1][tip], frames[12][tip]], [p3, p10], 1e-9)  # held before and after them


def _rig_on_two_nla_tracks(scene: bpy.types.Scene) -> tuple[bpy.types.Object, list]:
    """Keys at 1, 3, 10 played by a strip from frame 20 on one track and from 50 on another."""
    rig = ex.chain_rig(scene, "nla", [(0, 0, 0), (0.01, 0, 0)])
    for frame, angle in ((1, 0.0), (3, 0.5), (10, 1.0)):
        ex.key_rotation(rig, "nla.0", frame, (0, 1, 0), angle)
    anim = rig.animation_data
    action, slot = anim.action, getattr(anim, "action_slot", None)
    anim.action = None
    tracks = []
    for start in (20, 50):
        track = anim.nla_tracks.new()
        strip = track.strips.new(f"from {start}", start, action)
        if slot is not None and getattr(strip, "action_slot", None) is None:
            strip.action_slot = slot
        tracks.append(track)
    return rig, tracks


def test_keyed_frames_are_where_the_nla_plays_them(scene):
    rig, tracks = _rig_on_two_nla_tracks(scene)
    assert targets.keyed_frames(rig) == [20, 22, 29, 50, 52, 59]
    tracks[0].strips[0].use_reverse = True  # plays its action from the strip's end back
    assert targets.keyed_frames(rig) == [20, 27, 29, 50, 52, 59]
    tracks[0].strips[0].repeat = 1.5  # each repeat backwards from its own end: 29, then 38 cut at 33.5
    assert targets.keyed_frames(rig) == [20, 27, 29, 50, 52, 59]
    tracks[1].is_solo = True  # only the soloed track plays
    assert targets.keyed_frames(rig) == [50, 52, 59]
    rig.animation_data.use_nla = False  # nothing plays but the (empty) active action
    assert targets.keyed_frames(rig) == []


def test_reversed_strip_poses_hold_the_keyed_angles(scene):
    rig, tracks = _rig_on_two_nla_tracks(scene)
    tracks[0].strips[0].use_reverse = True
    tracks[1].mute = True
    (rod,) = bb.wire_from_bones([rig], scene=scene)
    bb.targets_from_keyframes(rig, scene=scene)
    tips = {p.frame: p.targets[0].position[:] for p in scene.bendit.poses}
    length = 0.01
    for frame, angle in ((20, 1.0), (27, 0.5), (29, 0.0)):  # rotation about +y takes +x to -z
        np.testing.assert_allclose(tips[frame], [length * np.cos(angle), 0, -length * np.sin(angle)], atol=1e-7)


@pytest.mark.parametrize("disable", ["hide_viewport", "excluded"])
def test_poses_of_a_rig_the_scene_does_not_evaluate_are_refused(scene, disable):
    # Blender does not evaluate such a rig: its poses read as the rest pose, or a stale frame.
    rig = ex.chain_rig(scene, "off", [(0, 0, 0), (0.01, 0, 0)])
    for frame, angle in ((1, 0.0), (10, 1.0)):
        ex.key_rotation(rig, "off.0", frame, (0, 1, 0), angle)
    bb.wire_from_bones([rig], scene=scene)
    if disable == "hide_viewport":
        rig.hide_viewport = True
    else:
        hidden = bpy.data.collections.new("rigs")
        scene.collection.children.link(hidden)
        hidden.objects.link(rig)
        scene.collection.objects.unlink(rig)
        bpy.context.view_layer.layer_collection.children["rigs"].exclude = True
    with pytest.raises(ValueError, match="not evaluated"):
        bb.targets_from_keyframes(rig, scene=scene)
    assert len(scene.bendit.poses) == 0


def test_a_trajectory_that_cannot_be_walked_changes_nothing(scene):
    wire = ex.poly_curve(scene, "lamp", POINTS)
    (rod,) = bb.wire_from_curves([wire])
    marker = bb.add_marker(scene, rod, 1.0, name="bulb")
    path = ex.poly_curve(scene, "path", [(0, 0, 0), (0.25, 0, 0), (0.25, 0.25, 0)])
    before = bb.targets_from_trajectory(path, marker, 5, scene=scene)
    path.data.splines[0].type = "NURBS"
    with pytest.raises(ValueError, match="NURBS"):
        bb.targets_from_trajectory(path, marker, 3, scene=scene)  # would drop path.003 and .004
    assert [p.name for p in scene.bendit.poses] == before
    rig = ex.chain_rig(scene, "rig", [(0, 0, 0), (0.01, 0, 0)])
    with pytest.raises(ValueError, match="not a curve"):
        bb.targets_from_trajectory(rig, marker, 3, scene=scene)


def test_wire_from_curves_again_drops_the_rods_of_deleted_splines(scene):
    ob = ex.poly_curve(scene, "two", POINTS)
    second = ob.data.splines.new("POLY")
    second.points.add(1)
    for p, co in zip(second.points, [(0, 0.1, 0, 1), (0.05, 0.1, 0, 1)], strict=True):
        p.co = co
    first, gone = bb.wire_from_curves([ob])
    marker = bb.add_marker(scene, gone, 0.5, name="on the second")
    ob.data.splines.remove(ob.data.splines[1])
    with pytest.raises(ValueError, match="on the second"):
        bb.wire_from_curves([ob])  # a marker sits on the rod that would go
    assert [r.name for r in scene.bendit.rods] == [first, gone]
    scene.bendit.markers.remove(scene.bendit.markers.find(marker))
    assert bb.wire_from_curves([ob]) == [first]
    assert [r["name"] for r in bb.scene_to_spec(scene, validate=False)["rods"]] == [first]


def _curve_of_three(scene: bpy.types.Scene) -> bpy.types.Object:
    ob = ex.poly_curve(scene, "three", [(0, 0, 0), (0.05, 0, 0)])
    for y in (0.1, 0.2):
        spline = ob.data.splines.new("POLY")
        spline.points.add(1)
        for p, co in zip(spline.points, [(0, y, 0, 1), (0.05, y, 0, 1)], strict=True):
            p.co = co
    return ob


def test_a_deleted_middle_spline_takes_its_own_rod_not_the_next(scene):
    # Blender renumbers the splines after a deleted one: the rod of spline 2 had silently
    # moved onto spline 1's successor's place, taking spline 1's rod with its marker along.
    ob = _curve_of_three(scene)
    first, middle, last = bb.wire_from_curves([ob])
    bb.add_marker(scene, last, 1.0, name="on the last")
    ob.data.splines.remove(ob.data.splines[1])
    assert bb.wire_from_curves([ob]) == [first, last]
    spec = bb.scene_to_spec(scene, validate=False)
    assert [r["name"] for r in spec["rods"]] == [first, last]
    assert_close(spec["rods"][1]["points"][0], [0, 0.2, 0], 1e-7)  # still the y = 0.2 spline
    assert [m["rod"] for m in spec["markers"]] == [last]


def test_splines_that_cannot_be_told_apart_after_a_deletion_are_refused(scene):
    ob = _curve_of_three(scene)
    rods = bb.wire_from_curves([ob])
    for spline in ob.data.splines:  # all alike now: which one went cannot be known
        for p in spline.points:
            p.co = (p.co[0], 0.0, 0.0, 1.0)
    ob.data.splines.remove(ob.data.splines[1])
    with pytest.raises(ValueError, match="cannot be told apart"):
        bb.wire_from_curves([ob])
    assert [r.name for r in scene.bendit.rods] == rods


def _replace_first_spline(ob: bpy.types.Object) -> None:
    """Spline 0 deleted and a new one drawn: the spline count is as before, the numbers shift."""
    ob.data.splines.remove(ob.data.splines[0])
    spline = ob.data.splines.new("POLY")
    spline.points.add(1)
    for p, co in zip(spline.points, [(0.3, 0, 0, 1), (0.35, 0, 0, 1)], strict=True):
        p.co = co


def test_a_spline_deleted_and_another_drawn_leaves_cables_and_markers_on_their_splines(scene):
    # Only a lower spline count had made the rods look for their splines: the rods, with the
    # cable and the marker on the last one, had silently moved onto the next spline.
    ob = _curve_of_three(scene)
    first, middle, last = bb.wire_from_curves([ob])
    bb.add_cable(scene, last, 1.0, anchor_location=(0, 0.2, -0.01), name="c")
    bb.add_marker(scene, last, 1.0, name="tip")
    _replace_first_spline(ob)
    rods = bb.wire_from_curves([ob])
    assert rods[:2] == [middle, last] and first not in rods
    spec = bb.scene_to_spec(scene, validate=False)
    points = {r["name"]: r["points"][0] for r in spec["rods"]}
    assert_close([points[middle], points[last], points[rods[2]]], [[0, 0.1, 0], [0, 0.2, 0], [0.3, 0, 0]], 1e-7)
    assert spec["cables"][0]["attach"]["rod"] == last and spec["markers"][0]["rod"] == last


def test_a_spec_is_refused_until_wire_from_curves_sees_a_spline_deleted_and_another_drawn(scene):
    ob = _curve_of_three(scene)
    first, _, last = bb.wire_from_curves([ob])
    ob.data.splines[0].points[0].co = (0, 0, 0.01, 1)  # an edit in place keeps its rod
    assert_close(bb.scene_to_spec(scene, validate=False)["rods"][0]["points"][0], [0, 0, 0.01], 1e-7)
    _replace_first_spline(ob)
    with pytest.raises(bb.SpecError, match=f"Rod {first}: .* deleted .* run Wire from Curves on three again"):
        bb.scene_to_spec(scene, validate=False)
    ob.data.splines.remove(ob.data.splines[2])
    with pytest.raises(bb.SpecError, match=f"Rod {first}: .* run Wire from Curves on three again"):
        bb.scene_to_spec(scene, validate=False)


def test_splines_that_meet_are_joined_and_held_once(scene):
    ob = ex.poly_curve(scene, "wire", [(0, 0, 0), (0.03, 0, 0)])
    second = ob.data.splines.new("POLY")
    second.points.add(1)
    second.points[0].co, second.points[1].co = (0.03, 0, 0, 1), (0.03, 0.03, 0, 1)
    bb.wire_from_curves([ob])
    spec = bb.scene_to_spec(scene, validate=False)
    assert spec["joints"] == [{"a": {"rod": "wire.0", "end": "end"}, "b": {"rod": "wire.1", "end": "start"}}]
    assert spec["supports"] == [{"rod": "wire.0", "s": 0.0, "type": "clamp"}]
    second.points[0].co = (0.03, 0.001, 0, 1)  # drawn apart again: the joint goes, the support comes back
    bb.wire_from_curves([ob])
    spec = bb.scene_to_spec(scene, validate=False)
    assert spec["joints"] == [] and [s["rod"] for s in spec["supports"]] == ["wire.0", "wire.1"]


def test_curve_ends_are_compared_at_the_start_frame_and_with_curves_outside_the_call(scene):
    first = ex.poly_curve(scene, "a", [(0, 0, 0), (0.03, 0, 0)])
    second = ex.poly_curve(scene, "b", [(0.03, 0, 0), (0.03, 0.03, 0)])
    second.location = (0, 0.01, 0)  # apart at the start frame, meeting at frame 10
    second.keyframe_insert("location", frame=1)
    second.location = (0, 0, 0)
    second.keyframe_insert("location", frame=10)
    scene.frame_set(10)
    bb.wire_from_curves([first, second])
    assert len(scene.bendit.joints) == 0  # read where the spec reads them, not at frame 10
    scene.frame_set(1)
    second.animation_data_clear()
    second.location = (0, 0, 0)
    bb.wire_from_curves([first, second])
    assert [r.support for r in scene.bendit.rods] == ["CLAMP", "NONE"]
    bb.wire_from_curves([second])  # again on b alone: it still hangs on a's end
    assert [r.support for r in scene.bendit.rods] == ["CLAMP", "NONE"] and len(scene.bendit.joints) == 1


def test_a_trajectory_curve_the_scene_does_not_evaluate_is_refused(scene):
    # Its world matrix is where Blender last computed it: an unlinked curve placed at x = 100
    # had given targets at x = 0, silently.
    wire = ex.poly_curve(scene, "lamp", POINTS)
    (rod,) = bb.wire_from_curves([wire])
    marker = bb.add_marker(scene, rod, 1.0, name="bulb")
    hidden = ex.poly_curve(scene, "hidden", [(0, 0, 0), (1, 0, 0)])
    hidden.hide_viewport = True
    unlinked = ex.poly_curve(scene, "unlinked", [(0, 0, 0), (1, 0, 0)])
    scene.collection.objects.unlink(unlinked)
    unlinked.location = (100.0, 0.0, 0.0)
    for path in (hidden, unlinked):
        with pytest.raises(ValueError, match=f"{path.name} is not"):
            bb.targets_from_trajectory(path, marker, 3, scene=scene)
    assert len(scene.bendit.poses) == 0


@pytest.mark.parametrize("n", [2.5, "3", True, 0, None])
def test_a_trajectory_pose_count_that_is_not_a_whole_number_is_named(scene, n):
    wire = ex.poly_curve(scene, "lamp", POINTS)
    (rod,) = bb.wire_from_curves([wire])
    marker = bb.add_marker(scene, rod, 1.0, name="bulb")
    path = ex.poly_curve(scene, "path", [(0, 0, 0), (0.25, 0, 0)])
    with pytest.raises(ValueError, match=r"n \(the trajectory's poses\)"):
        bb.targets_from_trajectory(path, marker, n, scene=scene)
    assert len(scene.bendit.poses) == 0


def test_a_coil_drawn_as_a_curve_gets_edges_that_turn_at_most_ten_degrees(scene):
    # Wire from Curves' 2 mm Segment had reached the spec as is: a 3 mm coil's chords turned 38°
    # and made it 4.4 % too stiff, where a JSON spec's default refines them (review).
    scene.unit_settings.scale_length = 1.0
    t = np.linspace(0.0, 2 * np.pi * 3, 600)
    coil = ex.poly_curve(scene, "coil", np.c_[3e-3 * np.cos(t), 3e-3 * np.sin(t), 5e-4 * t].tolist())
    straight = ex.poly_curve(scene, "stem", [(0.0, 0.02, 0.0), (0.05, 0.02, 0.0)])
    bb.wire_from_curves([coil, straight], scene=scene)
    segments = {r["name"]: r["segment_length"] for r in bb.scene_to_spec(scene, validate=False)["rods"]}
    assert segments["stem"] == pytest.approx(0.002)
    assert 0.5e-3 < segments["coil"] < 0.55e-3  # 10° of a 3 mm radius
