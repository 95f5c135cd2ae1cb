"""Scene-editing operators: thin wrappers over the public functions, errors reported."""

from __future__ import annotations

from typing import Any

import bpy
from bpy.props import EnumProperty, FloatProperty, IntProperty, StringProperty

from . import bones, cables, curves, markers, targets
from .reporting import guarded

SUPPORTS = [("CLAMP", "Clamp", "Position and orientation fixed"),
            ("PIN", "Pin", "Position fixed"), ("NONE", "Free", "Not held")]


def _active_rod(context: Any) -> str:
    settings = context.scene.bendit
    if not 0 <= settings.rod_index < len(settings.rods):
        raise ValueError("Pick a wire in the list first")
    return settings.rods[settings.rod_index].name


class BENDIT_OT_wire_from_bones(bpy.types.Operator):
    """Turn the selected armature's bone chains (or selected pose bones) into wires"""

    bl_idname = "bendit.wire_from_bones"
    bl_label = "Wire from Bones"
    bl_options = {"REGISTER", "UNDO"}

    segment_length_mm: FloatProperty(name="Segment (mm)", default=2.0, min=0.01)
    support: EnumProperty(name="Root", items=SUPPORTS, default="CLAMP")
    markers: EnumProperty(name="Markers", default="TIP", items=[
        ("TIP", "Tip", "A marker on the last bone's tail"),
        ("JOINTS", "Every joint", "A marker on every bone tail"), ("NONE", "None", "")])

    def execute(self, context: Any) -> set[str]:
        return guarded(self, lambda: "Wires: " + ", ".join(bones.wire_from_bones(
            context, segment_length_mm=self.segment_length_mm, support=self.support,
            markers=self.markers)))


class BENDIT_OT_wire_from_curves(bpy.types.Operator):
    """Turn each spline of the selected curves into a wire (rest shape as drawn)"""

    bl_idname = "bendit.wire_from_curves"
    bl_label = "Wire from Curves"
    bl_options = {"REGISTER", "UNDO"}

    segment_length_mm: FloatProperty(name="Segment (mm)", default=2.0, min=0.01)
    support: EnumProperty(name="Start", items=SUPPORTS, default="CLAMP")

    def execute(self, context: Any) -> set[str]:
        return guarded(self, lambda: "Wires: " + ", ".join(curves.wire_from_curves(
            context, segment_length_mm=self.segment_length_mm, support=self.support)))


class BENDIT_OT_targets_from_keyframes(bpy.types.Operator):
    """One target pose per keyed frame of the active armature's action"""

    bl_idname = "bendit.targets_from_keyframes"
    bl_label = "Poses from Keyframes"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            ob = context.active_object
            if ob is None or ob.type != "ARMATURE":
                raise ValueError("Make the keyframed armature active")
            return f"{len(targets.targets_from_keyframes(ob, scene=context.scene))} poses"
        return guarded(self, work)


class BENDIT_OT_targets_from_trajectory(bpy.types.Operator):
    """Target poses for the active marker along the active curve"""

    bl_idname = "bendit.targets_from_trajectory"
    bl_label = "Poses from Trajectory"
    bl_options = {"REGISTER", "UNDO"}

    count: IntProperty(name="Poses", default=8, min=1)

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            settings, ob = context.scene.bendit, context.active_object
            if ob is None or ob.type != "CURVE":
                raise ValueError("Make the trajectory curve active")
            if not 0 <= settings.marker_index < len(settings.markers):
                raise ValueError("Pick a marker in the list first")
            marker = settings.markers[settings.marker_index].name
            names = targets.targets_from_trajectory(ob, marker, self.count, scene=context.scene)
            return f"{len(names)} poses"
        return guarded(self, work)


class BENDIT_OT_add_marker(bpy.types.Operator):
    """Add a marker on the active wire"""

    bl_idname = "bendit.add_marker"
    bl_label = "Add Marker"
    bl_options = {"REGISTER", "UNDO"}

    s: FloatProperty(name="s", default=1.0, min=0.0, max=1.0)
    marker_name: StringProperty(name="Name", default="")

    def execute(self, context: Any) -> set[str]:
        return guarded(self, lambda: "Marker " + markers.add_marker(
            context.scene, _active_rod(context), self.s, self.marker_name or None))


class BENDIT_OT_add_cable(bpy.types.Operator):
    """Add a cable on the active wire, anchored at the 3D cursor"""

    bl_idname = "bendit.add_cable"
    bl_label = "Add Cable"
    bl_options = {"REGISTER", "UNDO"}

    s: FloatProperty(name="Attach s", default=1.0, min=0.0, max=1.0)
    max_tension: FloatProperty(name="Max tension (N)", default=10.0, min=0.0)

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            scene = context.scene
            name = cables.add_cable(scene, _active_rod(context), self.s,
                                    anchor_location=scene.cursor.location, max_tension=self.max_tension)
            scene.bendit.cable_index = len(scene.bendit.cables) - 1
            return f"Cable {name}"
        return guarded(self, work)


class BENDIT_OT_remove_cable(bpy.types.Operator):
    """Remove the active cable (and its anchor empty if no other cable uses it)"""

    bl_idname = "bendit.remove_cable"
    bl_label = "Remove Cable"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            settings = context.scene.bendit
            if not 0 <= settings.cable_index < len(settings.cables):
                raise ValueError("Pick a cable in the list first")
            name = settings.cables[settings.cable_index].name
            cables.remove_cable(context.scene, name)
            return f"Removed {name}"
        return guarded(self, work)


class BENDIT_OT_add_guide(bpy.types.Operator):
    """Add a guide (eyelet) to the active cable on the active wire"""

    bl_idname = "bendit.add_guide"
    bl_label = "Add Guide"
    bl_options = {"REGISTER", "UNDO"}

    s: FloatProperty(name="s", default=0.5, min=0.0, max=1.0)

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            settings = context.scene.bendit
            if not 0 <= settings.cable_index < len(settings.cables):
                raise ValueError("Pick a cable in the list first")
            rod = _active_rod(context)  # checked before the guide is added
            guide = settings.cables[settings.cable_index].guides.add()
            guide.rod, guide.s = rod, self.s
            return "Guide added"
        return guarded(self, work)


CLASSES = (
    BENDIT_OT_wire_from_bones, BENDIT_OT_wire_from_curves, BENDIT_OT_targets_from_keyframes,
    BENDIT_OT_targets_from_trajectory, BENDIT_OT_add_marker, BENDIT_OT_add_cable,
    BENDIT_OT_remove_cable, BENDIT_OT_add_guide,
)
