"""File > Export entries: design spec, bend program, servo trajectory (via ExportHelper)."""

from __future__ import annotations

import os
from typing import Any

import bpy
from bpy.props import EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from . import exports
from .reporting import guarded


class BENDIT_OT_save_spec(bpy.types.Operator, ExportHelper):
    """Save the scene's Bend-It design spec (JSON, spec v1)"""

    bl_idname = "bendit.save_spec"
    bl_label = "Bend-It Design Spec (.json)"
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    def execute(self, context: Any) -> set[str]:
        return guarded(self, lambda: "Saved " + exports.save_spec(context.scene, self.filepath))


class BENDIT_OT_export_bend_program(bpy.types.Operator, ExportHelper):
    """Export the designed wires' bend programs, one file per wire next to the chosen name"""

    bl_idname = "bendit.export_bend_program"
    bl_label = "Bend-It Bend Program"
    filename_ext = ".csv"
    filter_glob: StringProperty(default="*.csv;*.gcode;*.svg;*.diwire", options={"HIDDEN"})
    format: EnumProperty(name="Format", default="lra", items=[
        ("lra", "LRA (CSV)", "Length, rotation, angle per bend"),
        ("ybc", "YBC (CSV)", "Feed, bend, rotation per bend"),
        ("gcode", "G-code", "For a G-code driven bender"),
        ("svg", "SVG", "A drawing of each wire"),
        ("diwire", "DIWire", "The original DIWire's binary bend stream")])

    def execute(self, context: Any) -> set[str]:
        directory = os.path.dirname(self.filepath) or os.getcwd()
        return guarded(self, lambda: "Wrote " + ", ".join(exports.export_bend_program(
            context.scene, directory, self.format)))


class BENDIT_OT_export_servo(bpy.types.Operator, ExportHelper):
    """Export the per-frame servo trajectory of the designed cables (CSV)"""

    bl_idname = "bendit.export_servo"
    bl_label = "Bend-It Servo Trajectory (.csv)"
    filename_ext = ".csv"
    filter_glob: StringProperty(default="*.csv", options={"HIDDEN"})

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            path = exports.export_servo(context.scene, self.filepath)
            missed = exports.unconverged_frames(path)
            if missed:
                self.report({"WARNING"}, f"{len(missed)} frames did not converge (first {missed[0]}): "
                            "their rows are flagged not_converged")
            return "Wrote " + path

        return guarded(self, work)


CLASSES = (BENDIT_OT_save_spec, BENDIT_OT_export_bend_program, BENDIT_OT_export_servo)


def menu_export(self: Any, _context: Any) -> None:
    for cls in CLASSES:
        self.layout.operator(cls.bl_idname, text=cls.bl_label)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister() -> None:
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
