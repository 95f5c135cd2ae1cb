"""Settings stored in the .blend file (so they save, and undo with Ctrl+Z).

Lengths a user types are in millimetres (``*_mm``), as on the bending machine; scene
geometry stays in scene units and is converted to SI by :mod:`.units`.
No ``from __future__ import annotations`` here: Blender reads these annotations as objects.
"""

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)
from bpy.types import Object, PropertyGroup

from . import compat, presets, renaming
from .hardware_props import BenditHardwareSettings


def _is_empty(_self: PropertyGroup, ob: Object) -> bool:
    return ob.type == "EMPTY"


def _is_armature(_self: PropertyGroup, ob: Object) -> bool:
    return ob.type == "ARMATURE"


def _is_curve(_self: PropertyGroup, ob: Object) -> bool:
    return ob.type == "CURVE"


def _apply_preset(self: "BenditSettings", _context: bpy.types.Context) -> None:
    presets.apply_preset(self, self.preset)


def _rod_renamed(self: "BenditRod", _context: bpy.types.Context) -> None:
    renaming.renamed(self, "rods", renaming.follow_rod)


def _marker_renamed(self: "BenditMarker", _context: bpy.types.Context) -> None:
    renaming.renamed(self, "markers", renaming.follow_marker)


def _cable_renamed(self: "BenditCable", _context: bpy.types.Context) -> None:
    renaming.renamed(self, "cables", renaming.follow_cable)


# What a renamed item was called: its references are renamed from it (renaming.renamed).
_PREVIOUS_NAME = StringProperty(options={"HIDDEN"})


class BenditGuide(PropertyGroup):
    rod: StringProperty(name="Rod", description="Rod the eyelet or pulley sits on")
    s: FloatProperty(name="s", description="Arc-length fraction along the rod", min=0.0, max=1.0)
    offset: FloatVectorProperty(
        name="Offset", size=3, subtype="TRANSLATION",
        description="Standoff from the wire to the eyelet (world, rest shape, scene units)",
    )


class BenditCable(PropertyGroup):
    name: StringProperty(name="Name", update=_cable_renamed)
    previous_name: _PREVIOUS_NAME
    rod: StringProperty(name="Rod", description="Rod the cable is attached to")
    s: FloatProperty(name="s", default=1.0, min=0.0, max=1.0,
                     description="Attachment point as arc-length fraction")
    offset: FloatVectorProperty(name="Offset", size=3, subtype="TRANSLATION",
                                description="Standoff of the attachment point")
    guides: CollectionProperty(type=BenditGuide)
    guide_index: IntProperty()
    anchor: PointerProperty(
        type=Object, poll=_is_empty, name="Anchor",
        description="Empty at the anchor; its cube display is the box the anchor may move in",
    )
    max_tension: FloatProperty(name="Max tension (N)", default=10.0, min=0.0)
    initial_tension: FloatProperty(name="Initial tension (N)", default=1.0, min=0.0)
    servo_channel: IntProperty(name="Servo channel", default=0, min=0)
    spool_radius_mm: FloatProperty(name="Spool radius (mm)", default=8.0, min=0.1)


class BenditRod(PropertyGroup):
    name: StringProperty(name="Name", update=_rod_renamed)
    previous_name: _PREVIOUS_NAME
    source: EnumProperty(items=[("BONES", "Bones", "A bone chain"), ("CURVE", "Curve", "A curve")])
    armature: PointerProperty(type=Object, poll=_is_armature)
    bones: StringProperty(name="Bones", description="Chain from root to tip, comma separated")
    bridge_from: StringProperty(description="Bone whose tail the wire starts from: a branch bridged "
                                "to its parent's tail across a gap (bones.bridge_from)")
    curve: PointerProperty(type=Object, poll=_is_curve)
    spline_index: IntProperty(min=0)
    # What Wire from Curves last saw: its spline (type, points, first point) and the curve's
    # spline count, to follow the rods when Blender renumbers splines after a deletion.
    spline_key: StringProperty()
    spline_count: IntProperty(min=0)
    segment_length_mm: FloatProperty(name="Segment (mm)", default=2.0, min=0.01, max=1000.0)
    support: EnumProperty(
        name="Start support", default="CLAMP",
        items=[("CLAMP", "Clamp", "Position and orientation fixed"),
               ("PIN", "Pin", "Position fixed"), ("NONE", "Free", "Not held")],
    )


_ENDS = [("START", "Start", "The rod's first point"), ("END", "End", "The rod's last point")]


class BenditJoint(PropertyGroup):
    """Two rod ends that share one node (spec ``joints``): bone chains meeting at a point."""

    rod_a: StringProperty(name="Rod A")
    end_a: EnumProperty(name="End A", items=_ENDS, default="END")
    rod_b: StringProperty(name="Rod B")
    end_b: EnumProperty(name="End B", items=_ENDS, default="START")


class BenditMarker(PropertyGroup):
    name: StringProperty(name="Name", update=_marker_renamed)
    previous_name: _PREVIOUS_NAME
    rod: StringProperty(name="Rod")
    s: FloatProperty(name="s", default=1.0, min=0.0, max=1.0)
    armature: PointerProperty(type=Object, poll=_is_armature,
                              description="Rig whose bone gives this marker's targets")
    bone: StringProperty(name="Bone", description="The target is this bone's tail")


class BenditTarget(PropertyGroup):
    """One marker in one pose: ``name`` is the marker; positions are SI, world space."""

    position: FloatVectorProperty(size=3)
    achieved: FloatVectorProperty(size=3)
    error: FloatProperty(default=-1.0, description="Distance achieved-target in metres, -1 unknown")


class BenditTension(PropertyGroup):
    value: FloatProperty(name="Tension (N)", default=1.0, min=0.0)


class BenditPose(PropertyGroup):
    frame: IntProperty(name="Frame")
    # Metres per Blender unit when the targets were taken (0: files from before it was kept).
    # Targets follow a later change of the unit scale, as the rods read from the rig do.
    metres_per_unit: FloatProperty(default=0.0, min=0.0)
    targets: CollectionProperty(type=BenditTarget)
    tensions: CollectionProperty(type=BenditTension)
    converged: BoolProperty()
    error_max: FloatProperty(default=-1.0)


class BenditAlternative(PropertyGroup):
    type: StringProperty()
    score: FloatProperty()
    params_json: StringProperty()


class BenditTemplate(PropertyGroup):
    rod: StringProperty()
    type: StringProperty()
    s_start: FloatProperty()
    s_end: FloatProperty()
    score: FloatProperty()
    params_json: StringProperty()
    alternatives: CollectionProperty(type=BenditAlternative)
    alternative_index: IntProperty()


class BenditTemplatePin(PropertyGroup):
    """A designer's template choice (spec ``options.template_pins``): slot ``slot`` of ``rod``."""

    rod: StringProperty()
    slot: IntProperty(min=0)
    type: StringProperty()


class BenditSettings(PropertyGroup):
    preset: EnumProperty(name="Preset", items=presets.PRESET_ITEMS, default="STEEL_R05",
                         update=_apply_preset)
    radius_mm: FloatProperty(name="Wire radius (mm)", default=0.5, min=0.01)
    youngs_modulus_gpa: FloatProperty(name="Young's modulus (GPa)", default=209.0, min=0.0)
    shear_modulus_gpa: FloatProperty(name="Shear modulus (GPa)", default=80.0, min=0.0)
    yield_strength_gpa: FloatProperty(name="Yield strength (GPa)", default=1.6, min=0.0)
    density: FloatProperty(name="Density (kg/m³)", default=7850.0, min=0.0)
    template_length_mm: FloatProperty(name="Template length (mm)", default=20.0, min=0.0)
    h_max_mm: FloatProperty(name="h max (mm)", default=40.0, min=0.0)
    d_min_mm: FloatProperty(name="d min (mm)", default=7.0, min=0.0)
    alpha_max_deg: FloatProperty(name="α max (°)", default=120.0, min=0.0, max=180.0)
    use_gravity: BoolProperty(name="Gravity", description="Apply the scene's gravity")
    rods: CollectionProperty(type=BenditRod)
    rod_index: IntProperty()
    joints: CollectionProperty(type=BenditJoint)
    markers: CollectionProperty(type=BenditMarker)
    marker_index: IntProperty()
    cables: CollectionProperty(type=BenditCable)
    cable_index: IntProperty()
    poses: CollectionProperty(type=BenditPose)
    pose_index: IntProperty()
    templates: CollectionProperty(type=BenditTemplate)
    template_index: IntProperty()
    template_pins: CollectionProperty(type=BenditTemplatePin)
    max_iterations: IntProperty(name="Max iterations", default=500, min=1)
    tolerance: FloatProperty(name="Tolerance", default=1e-6, min=0.0, precision=8)
    cable_weight: FloatProperty(name="Cable weight", default=1e-6, min=0.0, precision=8)
    template_choice: EnumProperty(
        name="Templates", default="SIMILARITY",
        items=[("SIMILARITY", "Retrieved", "Stage 3 takes the database's best matches"),
               ("WIRE", "Also in the wire", "Stage 3 also tries every template type in the wire and "
                "keeps the better result (slower: about three times Stage 3's time)")])
    user_templates_file: StringProperty(
        name="User templates", subtype="FILE_PATH", options=compat.RELATIVE_PATH_OPTIONS,
        description="A JSON file of your own fabricable templates (docs/templates.md); the design "
        "retrieves and places them like the built-ins")
    stage_material: BoolProperty(name="Material", default=True)
    stage_generic: BoolProperty(name="Generic", default=True)
    stage_fabricable: BoolProperty(name="Fabricable", default=True)
    result_json: StringProperty(description="Last design result (spec-v1 result JSON)")
    hardware: PointerProperty(type=BenditHardwareSettings)


class BenditObjectSettings(PropertyGroup):
    mass: FloatProperty(name="Mass (kg)", default=0.0, min=0.0,
                        description="An empty with a mass > 0 is a point mass on the nearest rod")
    result_of: StringProperty(description="Set on objects written by apply_result")


CLASSES = (
    BenditGuide, BenditCable, BenditRod, BenditJoint, BenditMarker, BenditTarget, BenditTension, BenditPose,
    BenditAlternative, BenditTemplate, BenditTemplatePin, BenditHardwareSettings,
    BenditSettings, BenditObjectSettings,
)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.bendit = PointerProperty(type=BenditSettings)
    bpy.types.Object.bendit = PointerProperty(type=BenditObjectSettings)


def unregister() -> None:
    del bpy.types.Object.bendit
    del bpy.types.Scene.bendit
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
