"""Blender side of Bend-It: the only part of the package that imports ``bpy``.

Batch scripts call these functions directly; each operator is a thin wrapper over one.

- :func:`wire_from_bones`, :func:`wire_from_curves`: rods from bone chains or splines.
- :func:`targets_from_keyframes`, :func:`targets_from_trajectory`: target poses.
- :func:`add_marker`, :func:`add_cable`, :func:`remove_cable`, :func:`add_mass`: design inputs;
  :func:`remove_rod`, :func:`remove_marker`, :func:`remove_pose`, :func:`remove_guide` take them back.
- :func:`scene_to_spec`: the spec-v1 dict (SI units, world space) of a scene.
- :func:`design`, :func:`simulate`: synchronous calls into the core (scene untouched).
- :func:`apply_result`: wires, pose shape keys, markers and templates into the scene.
- :func:`save_spec`, :func:`export_bend_program`, :func:`export_servo`: files
  (:func:`unconverged_frames`: a servo file's frames flagged not converged).
- :func:`choose_template_alternative`: the designer's pick of a bending template.
- :func:`save_user_preset`, :func:`load_user_preset`, :func:`remove_user_preset`: the user's
  own wire and machine presets (Blender preset files).
- :func:`play_on_hardware`: stream the servo trajectory to a Maestro or SSC-32 in step with
  the timeline (a session; :func:`stop_hardware` ends them all).
"""

import bpy

from . import (
    design_op,
    export_ops,
    hardware_ops,
    operators,
    panels,
    properties,
    removal_ops,
    ui_lists,
    user_presets,
)
from .bones import wire_from_bones
from .cables import add_cable, remove_cable
from .core import design, simulate
from .curves import wire_from_curves
from .exports import export_bend_program, export_servo, save_spec, unconverged_frames
from .hardware_playback import PlaybackError, play_on_hardware
from .hardware_playback import stop_all as stop_hardware
from .markers import add_marker
from .masses import add_mass
from .removal import remove_guide, remove_marker, remove_pose, remove_rod
from .results import apply_result
from .scene_to_spec import SpecError, scene_to_spec
from .targets import targets_from_keyframes, targets_from_trajectory
from .templates import choose_template_alternative
from .user_presets import load_user_preset, remove_user_preset, save_user_preset

__all__ = [
    "PlaybackError", "SpecError", "add_cable", "add_marker", "add_mass", "apply_result",
    "choose_template_alternative", "design", "export_bend_program", "export_servo",
    "load_user_preset", "play_on_hardware", "remove_cable", "remove_guide", "remove_marker",
    "remove_pose", "remove_rod", "remove_user_preset", "save_spec",
    "save_user_preset", "scene_to_spec", "simulate", "stop_hardware", "targets_from_keyframes",
    "targets_from_trajectory", "unconverged_frames", "wire_from_bones", "wire_from_curves",
]

_CLASSES = (*operators.CLASSES, *removal_ops.CLASSES, *ui_lists.CLASSES, *user_presets.CLASSES, *panels.CLASSES)


def register() -> None:
    properties.register()
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    design_op.register()
    export_ops.register()
    hardware_ops.register()


def unregister() -> None:
    hardware_ops.unregister()
    export_ops.unregister()
    design_op.unregister()
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
    properties.unregister()
