"""User presets for the wire and machine settings (Blender's own preset files).

A preset is a small Python file under ``<user scripts>/presets/bendit/wire_machine/`` written
by :class:`BENDIT_OT_add_wire_preset` (``bl_operators.presets.AddPresetBase``) and listed by
:class:`BENDIT_MT_wire_presets`; picking it runs ``script.execute_preset``. Batch scripts
call :func:`save_user_preset` and :func:`load_user_preset`.
"""

from __future__ import annotations

import os
from typing import Any

import bpy
from bl_operators.presets import AddPresetBase

SUBDIR = os.path.join("bendit", "wire_machine")
# Every setting of the "Wire and Machine" panel except the built-in ``preset`` enum.
VALUES = ("radius_mm", "youngs_modulus_gpa", "shear_modulus_gpa", "yield_strength_gpa",
          "density", "template_length_mm", "h_max_mm", "d_min_mm", "alpha_max_deg",
          "use_gravity")


class BENDIT_MT_wire_presets(bpy.types.Menu):
    """User presets of wire material and bending machine"""

    bl_label = "Wire Presets"
    preset_subdir = SUBDIR
    preset_operator = "script.execute_preset"
    draw = bpy.types.Menu.draw_preset


class BENDIT_OT_add_wire_preset(AddPresetBase, bpy.types.Operator):
    """Save the wire and machine settings as a preset (or remove the active one)"""

    bl_idname = "bendit.add_wire_preset"
    bl_label = "Add Wire Preset"
    preset_menu = "BENDIT_MT_wire_presets"
    preset_subdir = SUBDIR
    # The file first marks the built-in choice Custom, so its update cannot overwrite values.
    preset_defines = ["settings = bpy.context.scene.bendit", "settings.preset = 'CUSTOM'"]
    preset_values = [f"settings.{name}" for name in VALUES]


CLASSES = (BENDIT_MT_wire_presets, BENDIT_OT_add_wire_preset)


def draw_menu(layout: Any) -> None:
    """The preset menu with add and remove buttons (as Blender's own preset headers)."""
    row = layout.row(align=True)
    row.menu(BENDIT_MT_wire_presets.__name__, text=BENDIT_MT_wire_presets.bl_label)
    row.operator(BENDIT_OT_add_wire_preset.bl_idname, text="", icon="ADD")
    row.operator(BENDIT_OT_add_wire_preset.bl_idname, text="", icon="REMOVE").remove_active = True


def preset_path(name: str) -> str | None:
    """The file of the user preset called ``name``, or None."""
    return bpy.utils.preset_find(AddPresetBase.as_filename(name), SUBDIR)


def save_user_preset(name: str) -> str:
    """Save the current scene's wire and machine settings as preset ``name``; return its file."""
    if bpy.ops.bendit.add_wire_preset(name=name) != {"FINISHED"} or not preset_path(name):
        raise ValueError(f"Could not save preset {name!r} (does it exist already?)")
    return preset_path(name) or ""


def load_user_preset(name: str) -> None:
    """Apply user preset ``name`` to the current scene."""
    path = preset_path(name)
    if path is None:
        raise ValueError(f"No wire preset named {name!r}")
    bpy.ops.script.execute_preset(filepath=path, menu_idname=BENDIT_MT_wire_presets.__name__)


def remove_user_preset(name: str) -> None:
    """Delete user preset ``name`` (its file)."""
    if preset_path(name) is None:
        raise ValueError(f"No wire preset named {name!r}")
    # The remove path looks the file up by its file name, not by the name as typed.
    bpy.ops.bendit.add_wire_preset(name=AddPresetBase.as_filename(name), remove_name=True)
    if preset_path(name) is not None:
        raise ValueError(f"Could not remove preset {name!r} (a bundled, read-only preset?)")
