"""The "Bend-It" tab of the 3D view sidebar: one sub-panel per step of the workflow."""

from __future__ import annotations

import math
from typing import Any

import bpy

from . import compat, design_job, units, user_presets
from .hardware_ops import BENDIT_PT_hardware

# Incremented by every draw of the main panel: tests check the sidebar really drew it.
DRAW_COUNT = [0]


class _Sidebar:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Bend-It"


class BENDIT_PT_main(_Sidebar, bpy.types.Panel):
    bl_label = "Bend-It"

    def draw(self, context: Any) -> None:
        DRAW_COUNT[0] += 1
        layout, settings = self.layout, context.scene.bendit
        row = layout.row(align=True)
        row.operator("bendit.wire_from_bones", icon="BONE_DATA")
        row.operator("bendit.wire_from_curves", icon="CURVE_DATA")
        row = layout.row()
        row.template_list("BENDIT_UL_rods", "", settings, "rods", settings, "rod_index", rows=2)
        row.column(align=True).operator("bendit.remove_rod", icon="REMOVE", text="")
        if 0 <= settings.rod_index < len(settings.rods):
            rod = settings.rods[settings.rod_index]
            row = layout.row(align=True)
            row.prop(rod, "support")
            row.prop(rod, "segment_length_mm")
        ob = context.active_object
        if ob is not None and ob.type == "EMPTY":
            layout.prop(ob.bendit, "mass", text=f"{ob.name} mass (kg)")


class BENDIT_PT_material(_Sidebar, bpy.types.Panel):
    bl_label = "Wire and Machine"
    bl_parent_id = "BENDIT_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context: Any) -> None:
        layout, settings = self.layout, context.scene.bendit
        user_presets.draw_menu(layout)
        layout.prop(settings, "preset")
        col = layout.column(align=True)
        for name in ("radius_mm", "youngs_modulus_gpa", "shear_modulus_gpa",
                     "yield_strength_gpa", "density", "template_length_mm", "h_max_mm",
                     "d_min_mm", "alpha_max_deg"):
            col.prop(settings, name)
        row = layout.row()
        row.prop(settings, "use_gravity")
        if settings.use_gravity:  # the scene's gravity in SI: a millimetre scene's default is 1000x weak
            g = math.dist(units.acceleration_to_si(context.scene, context.scene.gravity), (0, 0, 0))
            row.label(text=f"{g:.3g} m/s²", icon="ERROR" if not 1.0 <= g <= 100.0 else "NONE")


class BENDIT_PT_poses(_Sidebar, bpy.types.Panel):
    bl_label = "Markers and Poses"
    bl_parent_id = "BENDIT_PT_main"

    def draw(self, context: Any) -> None:
        layout, settings = self.layout, context.scene.bendit
        row = layout.row()
        row.template_list("BENDIT_UL_markers", "", settings, "markers", settings,
                          "marker_index", rows=2)
        col = row.column(align=True)
        col.operator("bendit.add_marker", icon="ADD", text="")
        col.operator("bendit.remove_marker", icon="REMOVE", text="")
        row = layout.row(align=True)
        row.operator("bendit.targets_from_keyframes", icon="KEYFRAME")
        row.operator("bendit.targets_from_trajectory", icon="CURVE_PATH")
        row = layout.row()
        row.template_list("BENDIT_UL_poses", "", settings, "poses", settings, "pose_index", rows=3)
        row.column(align=True).operator("bendit.remove_pose", icon="REMOVE", text="")


class BENDIT_PT_cables(_Sidebar, bpy.types.Panel):
    bl_label = "Cables"
    bl_parent_id = "BENDIT_PT_main"

    def draw(self, context: Any) -> None:
        layout, settings = self.layout, context.scene.bendit
        row = layout.row()
        row.template_list("BENDIT_UL_cables", "", settings, "cables", settings, "cable_index",
                          rows=2)
        col = row.column(align=True)
        col.operator("bendit.add_cable", icon="ADD", text="")
        col.operator("bendit.remove_cable", icon="REMOVE", text="")
        if not 0 <= settings.cable_index < len(settings.cables):
            return
        cable = settings.cables[settings.cable_index]
        layout.prop_search(cable, "rod", settings, "rods")
        layout.prop(cable, "s")
        layout.prop(cable, "offset")
        layout.prop(cable, "anchor")
        layout.prop(cable, "max_tension")
        row = layout.row()
        row.template_list("BENDIT_UL_guides", "", cable, "guides", cable, "guide_index", rows=2)
        col = row.column(align=True)
        col.operator("bendit.add_guide", icon="ADD", text="")
        col.operator("bendit.remove_guide", icon="REMOVE", text="")


def _draw_job(layout: Any) -> bool:
    """The running design or refinement's progress in place of its button; False if none runs."""
    if not design_job.ACTIVE:
        return False
    job = design_job.ACTIVE[0]
    s = job.status
    compat.draw_progress(layout, s.fraction, f"{job.label}: {s.stage} #{s.iteration}")
    layout.label(text=f"{s.error_text()} — Esc cancels")
    return True


class BENDIT_PT_design(_Sidebar, bpy.types.Panel):
    bl_label = "Design"
    bl_parent_id = "BENDIT_PT_main"

    def draw(self, context: Any) -> None:
        layout, settings = self.layout, context.scene.bendit
        row = layout.row(align=True)
        for stage in ("material", "generic", "fabricable"):
            row.prop(settings, f"stage_{stage}", toggle=True)
        col = layout.column(align=True)
        col.prop(settings, "max_iterations")
        col.prop(settings, "tolerance")
        col.prop(settings, "template_choice")
        col.prop(settings, "user_templates_file")
        if not _draw_job(layout):
            layout.operator("bendit.design", icon="PLAY")


class BENDIT_PT_results(_Sidebar, bpy.types.Panel):
    bl_label = "Templates and Export"
    bl_parent_id = "BENDIT_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context: Any) -> None:
        layout, settings = self.layout, context.scene.bendit
        layout.template_list("BENDIT_UL_templates", "", settings, "templates", settings,
                             "template_index", rows=2)
        if 0 <= settings.template_index < len(settings.templates):
            item = settings.templates[settings.template_index]
            layout.template_list("BENDIT_UL_alternatives", "", item, "alternatives", item,
                                 "alternative_index", rows=2)
            if not _draw_job(layout):
                layout.operator("bendit.choose_template_alternative")
        col = layout.column(align=True)
        col.operator("bendit.save_spec", icon="FILE")
        col.operator("bendit.export_bend_program", icon="EXPORT")
        col.operator("bendit.export_servo", icon="EXPORT")


CLASSES = (BENDIT_PT_main, BENDIT_PT_material, BENDIT_PT_poses, BENDIT_PT_cables,
           BENDIT_PT_design, BENDIT_PT_results, BENDIT_PT_hardware)
