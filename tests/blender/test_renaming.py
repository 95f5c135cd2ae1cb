"""Renaming a wire, marker or cable in the sidebar lists: what refers to it by name follows."""

from __future__ import annotations

import bpy
import example_scenes as ex
import pytest
from bendit import blender as bb

MM = 1e-3


def _two_curves(scene: bpy.types.Scene) -> tuple[str, str]:
    """Two curve wires meeting end to start: a joint between them."""
    first = bb.wire_from_curves([ex.poly_curve(scene, "a", [(0, 0, 0), (50 * MM, 0, 0)])], scene=scene)[0]
    second = bb.wire_from_curves([ex.poly_curve(scene, "b", [(50 * MM, 0, 0), (50 * MM, 50 * MM, 0)])],
                                 scene=scene)[0]
    return first, second


def test_a_renamed_wire_keeps_its_markers_cables_guides_pins_and_templates():
    # Its marker and cable had kept the old name: the spec lost the marker's rod and the cable's.
    finger = ex.finger()
    settings = finger.bendit
    old = settings.rods[0].name
    pin = settings.template_pins.add()
    pin.rod, pin.slot, pin.type = old, 0, "T3"
    template = settings.templates.add()
    template.rod, template.type, template.name = old, "T3", f"{old} T3 0.20–0.40"
    template.s_start, template.s_end = 0.2, 0.4
    settings.rods[0].name = "index"
    cable = settings.cables["flexor"]
    assert [m.rod for m in settings.markers] == ["index"] and cable.rod == "index"
    assert [g.rod for g in cable.guides] == ["index", "index"]
    assert (pin.rod, template.rod, template.name) == ("index", "index", "index T3 0.20–0.40")
    spec = bb.scene_to_spec(finger)
    assert spec["options"]["template_pins"] == [{"rod": "index", "slot": 0, "type": "T3"}]
    assert [m["rod"] for m in spec["markers"]] == ["index"] and spec["cables"][0]["attach"]["rod"] == "index"


def test_a_renamed_wire_keeps_its_joints():
    scene = ex.empty_scene()
    first, second = _two_curves(scene)
    scene.bendit.rods[first].name = "upper"
    (joint,) = scene.bendit.joints
    assert {joint.rod_a, joint.rod_b} == {"upper", second} and "upper" in joint.name
    spec = bb.scene_to_spec(scene, validate=False)
    assert {spec["joints"][0]["a"]["rod"], spec["joints"][0]["b"]["rod"]} == {"upper", second}


def test_a_renamed_marker_keeps_its_targets_and_a_renamed_cable_its_tensions():
    # The poses had silently lost the marker's targets and the cable's tensions.
    finger = ex.finger()
    settings = finger.bendit
    before = bb.scene_to_spec(finger)["poses"]
    marker = settings.markers[0].name
    settings.markers[0].name = "fingertip"
    settings.cables["flexor"].name = "tendon"
    after = bb.scene_to_spec(finger)["poses"]
    assert [p["targets"] for p in after] == [{"fingertip": p["targets"][marker]} for p in before]
    assert [p["tensions"] for p in after] == [{"tendon": p["tensions"]["flexor"]} for p in before]


def test_a_name_another_item_has_gets_a_number_and_an_empty_one_goes_back():
    finger = ex.finger()
    settings = finger.bendit
    bb.add_marker(finger, settings.rods[0].name, 0.5, name="mid")
    tip = settings.markers[0]
    tip.name = "mid"  # two markers of one name: a target could not tell which it is of
    assert tip.name == "mid.001" and all("mid.001" in p.targets for p in settings.poses)
    tip.name = ""
    assert tip.name == "mid.001"
    bb.scene_to_spec(finger)


@pytest.mark.parametrize("rename, message", [
    (lambda s: s.markers[0], r"Pose finger\.f1 names finger\.2, but no marker is named so "
                             r"\(renamed\? name the marker finger\.2 again, or take the pose's targets again\)"),
    (lambda s: s.cables["flexor"], r"Pose finger\.f1 names flexor, but no cable is named so"),
], ids=["marker", "cable"])
def test_references_left_dangling_by_a_rename_in_an_older_file_are_refused_by_name(rename, message):
    # Files saved before renames followed hold such references: they had been dropped silently.
    finger = ex.finger()
    item = rename(finger.bendit)
    item.previous_name = ""  # as read from such a file
    item.name = "renamed"
    with pytest.raises(bb.SpecError, match=message):
        bb.scene_to_spec(finger)


def test_a_joint_left_on_a_rod_renamed_in_an_older_file_is_refused_by_name():
    scene = ex.empty_scene()
    first, _ = _two_curves(scene)
    rod = scene.bendit.rods[first]
    rod.previous_name = ""
    rod.name = "upper"
    with pytest.raises(bb.SpecError, match=f"Joint .* names {first}, but no rod is named so"):
        bb.scene_to_spec(scene, validate=False)
