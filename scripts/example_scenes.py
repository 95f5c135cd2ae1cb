"""Builders for the example scenes (run inside Blender or with the ``bpy`` module).

Used by ``scripts/make_examples`` to write blend_examples/*.blend and by the tests, so the
shipped examples and the tested scenes are the same code.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import bpy
from bendit import blender as bb
from mathutils import Quaternion, Vector

MM = 1e-3


def empty_scene() -> bpy.types.Scene:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.unit_settings.length_unit = "MILLIMETERS"
    return scene


def chain_rig(scene: bpy.types.Scene, name: str, joints: Sequence[Sequence[float]],
              location: Sequence[float] = (0.0, 0.0, 0.0)) -> bpy.types.Object:
    """An armature whose connected bones run through ``joints`` (object space, metres)."""
    arm = bpy.data.armatures.new(name)
    ob = bpy.data.objects.new(name, arm)
    ob.location = location
    scene.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    # Explicit context: from a timer in a real window the context has no active object.
    with bpy.context.temp_override(active_object=ob, object=ob):
        bpy.ops.object.mode_set(mode="EDIT")
    parent = None
    for i, (head, tail) in enumerate(zip(joints, joints[1:], strict=False)):
        bone = arm.edit_bones.new(f"{name}.{i}")
        bone.head, bone.tail = head, tail
        if parent is not None:
            bone.parent, bone.use_connect = parent, True
        parent = bone
    with bpy.context.temp_override(active_object=ob, object=ob):
        bpy.ops.object.mode_set(mode="OBJECT")
    return ob


def key_rotation(rig: bpy.types.Object, bone: str, frame: int, world_axis: Sequence[float],
                 angle: float) -> None:
    """Key ``bone`` rotated by ``angle`` about a rest-pose world axis (armature unrotated)."""
    pb = rig.pose.bones[bone]
    local_axis = rig.data.bones[bone].matrix_local.to_3x3().transposed() @ Vector(world_axis)
    pb.rotation_mode = "QUATERNION"
    pb.rotation_quaternion = Quaternion(local_axis, angle)
    pb.keyframe_insert("rotation_quaternion", frame=frame)


def poly_curve(scene: bpy.types.Scene, name: str,
               points: Sequence[Sequence[float]]) -> bpy.types.Object:
    cu = bpy.data.curves.new(name, "CURVE")
    cu.dimensions = "3D"
    spline = cu.splines.new("POLY")
    spline.points.add(len(points) - 1)
    for p, co in zip(spline.points, points, strict=True):
        p.co = (*co, 1.0)
    ob = bpy.data.objects.new(name, cu)
    scene.collection.objects.link(ob)
    return ob


def finger(fresh: bool = True) -> bpy.types.Scene:
    """3-bone finger, flexor cable on a palmar standoff, 4 keyed poses, r = 0.5 mm.

    ``fresh=False`` builds into the current scene (reloading factory settings from a timer
    in a running window crashes Blender 3.4).
    """
    scene = empty_scene() if fresh else bpy.context.scene
    rig = chain_rig(scene, "finger", [(0, 0, 0), (45 * MM, 0, 0), (75 * MM, 0, 0),
                                      (100 * MM, 0, 0)])
    curl = [(0.0, 0.0, 0.0), (0.3, 0.35, 0.3), (0.6, 0.7, 0.6), (0.9, 1.0, 0.8)]
    for frame, angles in zip((1, 10, 20, 30), curl, strict=True):
        for i, angle in enumerate(angles):
            key_rotation(rig, f"finger.{i}", frame, (0, 1, 0), angle)
    scene.frame_start, scene.frame_end = 1, 30
    scene.frame_set(1)
    scene.bendit.preset = "STEEL_R05"
    (rod,) = bb.wire_from_bones([rig], segment_length_mm=2.0)
    palmar = (0.0, 0.0, -4 * MM)
    bb.add_cable(scene, rod, 1.0, guides=[(rod, 0.3, palmar), (rod, 0.6, palmar)],
                 anchor_location=(-10 * MM, 0, -5 * MM), anchor_size=5 * MM, name="flexor",
                 offset=palmar)
    bb.targets_from_keyframes(rig, scene=scene)
    return scene


def dino_leg() -> bpy.types.Scene:
    """Hip-thigh-shin-foot rig with a 24-frame walk cycle and three cables, r = 1 mm."""
    scene = empty_scene()
    rig = chain_rig(scene, "dino_leg", [(0, 0, 0.12), (0.02, 0, 0.06), (-0.01, 0, 0.01),
                                        (0.03, 0, 0.0)])
    cycle = [(0.3, -0.4, 0.2), (0.0, 0.0, 0.0), (-0.3, 0.5, -0.2), (0.0, 0.3, 0.1),
             (0.3, -0.4, 0.2)]
    for frame, angles in zip((1, 7, 13, 19, 25), cycle, strict=True):
        for i, angle in enumerate(angles):
            key_rotation(rig, f"dino_leg.{i}", frame, (0, 1, 0), angle)
    scene.frame_start, scene.frame_end = 1, 24
    scene.frame_set(1)
    scene.bendit.preset = "STEEL_R1"
    (rod,) = bb.wire_from_bones([rig], markers="JOINTS")
    for name, s, side in (("front", 0.45, 1), ("back", 0.45, -1), ("foot", 1.0, 1)):
        bb.add_cable(scene, rod, s, guides=[(rod, 0.2, (side * 6 * MM, 0, 0))],
                     anchor_location=(side * 15 * MM, 0, 0.13), anchor_size=6 * MM,
                     name=name, offset=(side * 6 * MM, 0, 0))
    bb.targets_from_keyframes(rig, scene=scene)
    return scene


def lamp() -> bpy.types.Scene:
    """Spline lamp under gravity with a bulb mass; the bulb follows a straight line, r = 1 mm."""
    scene = empty_scene()
    wire = poly_curve(scene, "lamp", [(0, 0, 0), (0, 0, 0.08), (0.02, 0, 0.12),
                                      (0.06, 0, 0.13), (0.09, 0, 0.11)])
    scene.bendit.preset = "STEEL_R1"
    scene.bendit.use_gravity = True
    (rod,) = bb.wire_from_curves([wire])
    bb.add_mass(scene, (0.09, 0, 0.11), 0.02, name="bulb")
    bulb = bb.add_marker(scene, rod, 1.0, name="bulb")
    bb.add_cable(scene, rod, 0.6, guides=[(rod, 0.25, (5 * MM, 0, 0))],
                 anchor_location=(0.01, 0, 0.005), anchor_size=5 * MM, name="lift")
    path = poly_curve(scene, "bulb_path", [(0.09, 0, 0.11), (0.07, 0, 0.14)])
    bb.targets_from_trajectory(path, bulb, 5, scene=scene)
    return scene


def ladybug_leg() -> bpy.types.Scene:
    """A leg drawn in the XZ plane whose tip traces an arc in the XY plane, r = 0.5 mm."""
    scene = empty_scene()
    leg = poly_curve(scene, "ladybug_leg", [(0, 0, 0), (0.01, 0, 0.015), (0.025, 0, 0.02),
                                            (0.04, 0, 0.005)])
    scene.bendit.preset = "STEEL_R05"
    (rod,) = bb.wire_from_curves([leg])
    tip = bb.add_marker(scene, rod, 1.0, name="tip")
    bb.add_cable(scene, rod, 0.8, guides=[(rod, 0.4, (0, 0, -3 * MM))],
                 anchor_location=(-5 * MM, 0, -5 * MM), anchor_size=4 * MM, name="lift")
    arc = [(0.04 * math.cos(a), 0.04 * math.sin(a), 0.005) for a in (0.0, 0.15, 0.3, 0.45)]
    path = poly_curve(scene, "tip_path", arc)
    bb.targets_from_trajectory(path, tip, 6, scene=scene)
    return scene


EXAMPLES = {"finger": finger, "dino_leg": dino_leg, "lamp": lamp, "ladybug_leg": ladybug_leg}
