"""Cables, masses, presets, spec round-trip, saving, undo, UI registration, results, jobs."""

from __future__ import annotations

import json
import threading
import time

import bpy
import example_scenes as ex
import pytest
from bendit import blender as bb
from bendit.blender import design_job, panels
from conftest import assert_close, needs_core


def test_cable_spec_has_world_anchor_box_and_si_offsets(scene):
    finger = ex.finger()
    spec = bb.scene_to_spec(finger)
    (cable,) = spec["cables"]
    assert cable["attach"] == {"rod": "finger.finger.0", "s": 1.0,
                               "offset": pytest.approx([0, 0, -0.004])}
    assert [g["s"] for g in cable["guides"]] == pytest.approx([0.3, 0.6])
    assert_close(cable["anchor"], [-0.01, 0, -0.005], 1e-9)
    assert_close(cable["anchor_box"], [[-0.015, -0.005, -0.01], [-0.005, 0.005, 0.0]], 1e-9)
    anchor = finger.bendit.cables["flexor"].anchor
    anchor.scale = (2.0, 1.0, 1.0)  # stretching the cube stretches the box
    assert_close(bb.scene_to_spec(finger)["cables"][0]["anchor_box"][1][0], 0.0, 1e-9)


def test_the_template_choice_reaches_the_spec(scene):
    finger = ex.finger()
    assert bb.scene_to_spec(finger)["options"]["template_choice"] == "similarity"
    finger.bendit.template_choice = "WIRE"
    assert bb.scene_to_spec(finger)["options"]["template_choice"] == "wire"  # and it validates


USER_TEMPLATE = {"name": "U_bump",
                 "params": [{"name": "h", "lower": "d_min", "upper": "h_max", "initial": "d_min"}],
                 "vertices": [["0", "0"], ["0.3*l", "0"], ["0.3*l", "h"], ["0.65*l", "h"], ["0.65*l", "0"],
                              ["l", "0"]]}


def test_a_user_template_file_reaches_the_spec_and_a_bad_one_is_named(scene, tmp_path):
    finger = ex.finger()
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(USER_TEMPLATE))
    finger.bendit.user_templates_file = str(path)
    spec = bb.scene_to_spec(finger)  # and it validates
    assert [t["name"] for t in spec["options"]["user_templates"]] == ["U_bump"]
    path.write_text(json.dumps({**USER_TEMPLATE, "vertices": [["0", "0"], ["0.5*l", "0"]]}))
    with pytest.raises(bb.SpecError, match="User templates: .*mine.json: template U_bump: vertices must run"):
        bb.scene_to_spec(finger)
    finger.bendit.user_templates_file = str(tmp_path / "gone.json")
    with pytest.raises(bb.SpecError, match="User templates: cannot read .*gone.json"):
        bb.scene_to_spec(finger)


def test_file_fields_take_blend_relative_paths_without_a_warning(scene):
    import warnings

    from bendit.blender import compat

    if not compat.RELATIVE_PATH_OPTIONS:
        pytest.skip(f"Blender {bpy.app.version_string} has no PATH_SUPPORTS_BLEND_RELATIVE")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # 5.0 warned: "does not support blend relative" paths
        scene.bendit.user_templates_file = "//templates.json"
        scene.bendit.hardware.trajectory_path = "//servo.csv"
    assert scene.bendit.user_templates_file == "//templates.json"


def test_each_new_cable_gets_its_own_servo_channel(scene):
    # All had channel 0, so `servo` refused every scene with two cables ("two cables share a channel").
    leg = ex.dino_leg()
    channels = [c["channel"] for c in bb.scene_to_spec(leg)["servos"].values()]
    assert sorted(channels) == list(range(len(leg.bendit.cables))) and len(channels) == 3
    first = leg.bendit.cables[0].name
    bb.remove_cable(leg, first)
    rod = leg.bendit.rods[0].name
    bb.add_cable(leg, rod, 0.5, name="extra")
    assert leg.bendit.cables["extra"].servo_channel == 0  # the lowest free one


def test_add_cable_refuses_what_it_would_clamp_and_changes_nothing(scene):
    finger = ex.finger()
    rod = finger.bendit.rods[0].name
    before = (len(finger.bendit.cables), len(bpy.data.objects))
    for kwargs, message in [({"s": 1.5}, r"s: must be in \[0, 1\], got 1.5"),
                            ({"guides": [(rod, 7.0, (0, 0, 0))]}, r"guides\[0\]\.s: must be in"),
                            ({"max_tension": -5.0}, "max_tension must be a finite number >= 0")]:
        with pytest.raises(ValueError, match=message):
            bb.add_cable(finger, rod, **{"s": 1.0, **kwargs})
        assert (len(finger.bendit.cables), len(bpy.data.objects)) == before


def test_a_new_anchor_box_is_5_mm_in_any_unit_scale(scene):
    finger = ex.finger()
    finger.unit_settings.scale_length = 0.001
    name = bb.add_cable(finger, finger.bendit.rods[0].name, 1.0, name="mm")
    box = bb.scene_to_spec(finger, validate=False)["cables"][-1]["anchor_box"]
    assert_close([hi - lo for lo, hi in zip(*box, strict=True)], [0.01] * 3, 1e-9)
    assert finger.bendit.cables[name].anchor.empty_display_size == pytest.approx(5.0)


@pytest.mark.parametrize("fmt", ["lra", "diwire"])
def test_export_bend_program_offers_what_the_command_line_does(scene, tmp_path, fmt):
    from emulators.results import ZIGZAG, result_with, sampled

    scene.bendit.result_json = json.dumps(result_with([{"name": "zig", "rest_points": sampled(ZIGZAG),
                                                        "templates": []}]))
    (path,) = bb.export_bend_program(scene, str(tmp_path), format=fmt)
    assert path.endswith("zig." + {"lra": "csv", "diwire": "diwire"}[fmt])


def test_remove_cable_drops_its_tensions_and_anchor():
    finger = ex.finger()
    assert all("flexor" in p.tensions for p in finger.bendit.poses)
    bb.remove_cable(finger, "flexor")
    assert "flexor.anchor" not in bpy.data.objects
    assert all(len(p.tensions) == 0 for p in finger.bendit.poses)
    with pytest.raises(ValueError, match="No cable named flexor"):
        bb.remove_cable(finger, "flexor")


def test_mass_empty_attaches_to_nearest_rod_point():
    lamp = ex.lamp()
    spec = bb.scene_to_spec(lamp)
    assert spec["masses"] == [{"rod": "lamp", "s": pytest.approx(1.0), "mass": pytest.approx(0.02)}]
    assert spec["gravity"] == pytest.approx([0, 0, -9.81])
    lamp.bendit.use_gravity = False
    assert "gravity" not in bb.scene_to_spec(lamp)


def test_gravity_is_converted_with_the_unit_scale_and_masses_read_as_typed():
    # Blender shows scene.gravity times the unit scale: -9.81 m/s² typed in a millimetre scene
    # is stored as -9810, which went into the spec as is, 1000 times too strong.
    lamp = ex.lamp()
    lamp.unit_settings.scale_length = 0.001
    lamp.gravity = (0.0, 0.0, -9810.0)
    for ob in lamp.objects:
        if ob.bendit.mass > 0:
            ob.bendit.mass = 0.01
    spec = bb.scene_to_spec(lamp, validate=False)
    assert spec["gravity"] == pytest.approx([0, 0, -9.81], rel=1e-12)
    assert spec["masses"][0]["mass"] == 0.01  # not float32's 0.009999999776


@pytest.mark.parametrize("build", sorted(ex.EXAMPLES))
def test_examples_give_valid_specs_that_round_trip(build, tmp_path):
    from bendit.spec import validate_spec

    spec = bb.scene_to_spec(ex.EXAMPLES[build]())
    assert validate_spec(spec) == []
    path = bb.save_spec(bpy.context.scene, str(tmp_path / "spec.json"))
    assert json.loads(open(path).read()) == json.loads(json.dumps(spec))


def test_files_are_not_written_from_a_result_that_is_not_one_nor_to_a_name_that_is_none(tmp_path):
    scene = ex.finger()
    scene.bendit.result_json = "not json"  # a hand-edited or truncated scene property
    for export in (lambda: bb.export_bend_program(scene, str(tmp_path), "lra"),
                   lambda: bb.export_servo(scene, str(tmp_path / "servo.csv"))):
        with pytest.raises(ValueError, match="The stored result is not a Bend-It result"):
            export()
    for name in ("", str(tmp_path) + "/"):
        with pytest.raises(ValueError, match="Choose a file name for the spec"):
            bb.save_spec(scene, name)
    assert list(tmp_path.iterdir()) == []


def test_presets_fill_the_paper_table(scene):
    settings = scene.bendit
    settings.preset = "STEEL_R2"
    assert (settings.radius_mm, settings.template_length_mm, settings.h_max_mm,
            settings.d_min_mm) == (2.0, 72.0, 144.0, 25.0)
    settings.preset = "STEEL_R1"
    spec_material = bb.scene_to_spec  # read through the spec to check SI conversion
    ex.chain_rig(scene, "r", [(0, 0, 0), (0.05, 0, 0)])
    bb.wire_from_bones([bpy.data.objects["r"]])
    spec = spec_material(scene, validate=False)
    assert spec["material"]["radius"] == pytest.approx(1e-3)
    assert spec["machine"] == pytest.approx({"template_length": 0.032, "h_max": 0.064,
                                             "d_min": 0.011, "alpha_max_deg": 120.0})
    assert spec["material"]["youngs_modulus"] == pytest.approx(209e9)


def test_settings_survive_save_and_reload(tmp_path):
    ex.finger()
    path = str(tmp_path / "f.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    before = bb.scene_to_spec(bpy.context.scene)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    assert bb.scene_to_spec(bpy.context.scene) == before


def test_undo_restores_the_scene_after_an_operator():
    scene = ex.finger()
    bpy.ops.ed.undo_push(message="before")
    before = bb.scene_to_spec(scene)
    scene.bendit.cable_index = 0
    assert bpy.ops.bendit.remove_cable() == {"FINISHED"}
    assert len(bpy.context.scene.bendit.cables) == 0
    bpy.ops.ed.undo_push(message="remove")  # what the window manager does after an UI click
    bpy.ops.ed.undo()
    assert bb.scene_to_spec(bpy.context.scene) == before


def test_ui_is_registered_under_one_sidebar_tab():
    for name in ("BENDIT_PT_main", "BENDIT_PT_cables", "BENDIT_PT_design"):
        panel = getattr(bpy.types, name)
        assert (panel.bl_space_type, panel.bl_region_type, panel.bl_category) == \
            ("VIEW_3D", "UI", "Bend-It")
    for op in ("wire_from_bones", "wire_from_curves", "targets_from_keyframes", "add_marker",
               "add_cable", "remove_cable", "design", "save_spec", "export_bend_program",
               "export_servo", "choose_template_alternative"):
        assert hasattr(bpy.ops.bendit, op)
    drawn = {f.__name__ for f in bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize()}
    assert "menu_export" in drawn
    assert panels.DRAW_COUNT[0] >= 0


def _fake_result(scene: bpy.types.Scene) -> dict:
    spec = bb.scene_to_spec(scene)
    rod = spec["rods"][0]
    rest = [[x, y, z + 0.001] for x, y, z in rod["points"]]
    poses = [{"name": p["name"], "converged": True, "tensions": {"flexor": 1.0},
              "points": {rod["name"]: [[x, y + 0.002 * i, z] for x, y, z in rest]},
              "markers": {"finger.2": [0.1, 0.0, -0.001 * i]},
              "error": {"finger.2": 0.0005 * i}, "max_stress_ratio": 0.5}
             for i, p in enumerate(spec["poses"])]
    template = {"type": "T3", "s_start": 0.2, "s_end": 0.4, "params": {"a": 1}, "score": 0.01,
                "alternatives": [{"type": "T7", "params": {"b": 2}, "score": 0.02}]}
    return {"bendit_result": 1, "status": "converged", "spec": spec, "poses": poses,
            "rods": [{"name": rod["name"], "rest_points": rest, "templates": [template]}],
            "anchors": {"flexor": [-0.01, 0, -0.005]}, "summary": {}, "stages": []}


def test_apply_result_writes_wire_shape_keys_markers_and_templates():
    scene = ex.finger()
    result = _fake_result(scene)
    wires = bb.apply_result(scene, result)
    wire = wires["finger.finger.0"]
    assert wire.data.splines[0].type == "POLY" and wire.data.dimensions == "3D"
    assert wire.data.bevel_depth == pytest.approx(0.0005)
    assert_close([p.co[:3] for p in wire.data.splines[0].points],
                 result["rods"][0]["rest_points"], 1e-7)
    keys = wire.data.shape_keys.key_blocks
    assert [k.name for k in keys] == ["rest", *[p["name"] for p in result["poses"]]]
    scene.frame_set(scene.bendit.poses[2].frame)
    assert keys[3].value == pytest.approx(1.0) and keys[2].value == pytest.approx(0.0)
    assert_close([d.co for d in keys[3].data], result["poses"][2]["points"]["finger.finger.0"],
                 1e-7)
    assert scene.bendit.poses[3].error_max == pytest.approx(0.0015)
    achieved = bpy.data.objects["finger.2.achieved"]
    assert_close(achieved.matrix_world.translation, [0.1, 0, -0.002], 1e-7)
    assert [t.type for t in scene.bendit.templates] == ["T3"]
    bb.choose_template_alternative(scene, 0, 0)
    assert scene.bendit.templates[0].type == "T7"
    assert json.loads(scene.bendit.result_json)["rods"][0]["templates"][0]["type"] == "T7"
    # The pick is pinned for the next design (this result has no generic stage to refine from).
    assert bb.scene_to_spec(scene)["options"]["template_pins"] == \
        [{"rod": "finger.finger.0", "slot": 0, "type": "T7"}]
    bb.choose_template_alternative(scene, 0, 0)  # picking back replaces the pin, never adds
    assert bb.scene_to_spec(scene)["options"]["template_pins"] == \
        [{"rod": "finger.finger.0", "slot": 0, "type": "T3"}]
    bb.apply_result(scene, result)  # re-applying replaces, never duplicates
    assert sum(1 for ob in scene.objects if ob.bendit.result_of) == 3


def test_a_result_whose_templates_have_no_score_applies():
    """A design without the fabricable stage ends on generic templates: their score is null."""
    scene = ex.finger()
    result = _fake_result(scene)
    result["rods"][0]["templates"][0] |= {"type": "TG", "score": None, "alternatives": []}
    bb.apply_result(scene, result)
    assert [(t.type, t.score) for t in scene.bendit.templates] == [("TG", -1.0)]


def test_cancelled_job_leaves_the_scene_exactly_as_before():
    scene = ex.finger()
    before = (bb.scene_to_spec(scene), sorted(bpy.data.objects.keys()), scene.frame_current)
    started = threading.Event()

    def slow_core(spec, progress=None, cancel=None):
        for i in range(1000):
            progress({"stage": "material", "iteration": i, "objective": 1.0,
                      "error_max": 0.01, "stress_ratio": 0.5})
            started.set()
            if cancel.is_set():
                return {"bendit_result": 1, "status": "cancelled"}
            time.sleep(0.005)
        raise AssertionError("cancel was ignored")

    job = design_job.DesignJob(bb.scene_to_spec(scene), slow_core)
    job.start()
    assert started.wait(5)
    job.poll()
    assert job.status.stage == "material" and job.status.iteration >= 0
    job.stop()
    assert job.poll() and job.result == {"bendit_result": 1, "status": "cancelled"}
    assert (bb.scene_to_spec(scene), sorted(bpy.data.objects.keys()),
            scene.frame_current) == before


def test_core_errors_reach_the_user_as_messages():
    job = design_job.DesignJob({"options": {}}, lambda spec, **_: 1 / 0)
    job.start()
    job.stop()
    assert job.poll() and job.error == "ZeroDivisionError: division by zero"


@needs_core
def test_design_improves_the_finger(tmp_path):
    scene = ex.finger()
    result = bb.design(scene, stages=["material"])
    assert result["status"] in {"converged", "max_iterations"}
    bb.apply_result(scene, result)
    assert "finger.finger.0.wire" in bpy.data.objects


def test_user_wire_presets_save_load_and_remove(scene, tmp_path, monkeypatch):
    monkeypatch.setenv("BLENDER_USER_SCRIPTS", str(tmp_path))  # read by Blender at each call
    settings = scene.bendit
    settings.preset = "STEEL_R1"
    settings.radius_mm, settings.youngs_modulus_gpa, settings.d_min_mm = 0.75, 193.0, 9.5
    settings.use_gravity = True
    path = bb.save_user_preset("Stainless 0.75")
    assert path.startswith(str(tmp_path / "presets" / "bendit" / "wire_machine"))
    assert "BENDIT_MT_wire_presets" in dir(bpy.types)
    settings.preset = "STEEL_R2"
    settings.use_gravity = False
    bb.load_user_preset("Stainless 0.75")
    assert settings.preset == "CUSTOM"
    assert (settings.radius_mm, settings.youngs_modulus_gpa, settings.d_min_mm,
            settings.template_length_mm, settings.use_gravity) == \
        (pytest.approx(0.75), pytest.approx(193.0), pytest.approx(9.5), pytest.approx(32.0), True)
    with pytest.raises(ValueError, match="exist already"):
        bb.save_user_preset("Stainless 0.75")
    bb.remove_user_preset("Stainless 0.75")
    with pytest.raises(ValueError, match="No wire preset"):
        bb.load_user_preset("Stainless 0.75")


@needs_core
def test_picking_an_alternative_after_a_full_design_refines_the_wire_in_the_scene():
    scene = ex.finger()
    scene.bendit.max_iterations = 100  # enough for Stage 1 to label a region
    result = bb.design(scene)
    assert "generic" in result["design_state"]
    bb.apply_result(scene, result)
    # A marked point: the refined wire must be written anew even where its shape is the same
    # (T8 with equal tops is T7's shape, and retrieval may pick just that instance).
    bpy.data.objects["finger.finger.0.wire"].data.splines[0].points[3].co = (9.0, 9.0, 9.0, 1.0)
    before = [p.co[:3] for p in bpy.data.objects["finger.finger.0.wire"].data.splines[0].points]
    item = scene.bendit.templates[0]
    chosen = next(i for i, a in enumerate(item.alternatives) if a.type != item.type)
    wanted = item.alternatives[chosen].type
    assert bb.choose_template_alternative(scene, 0, chosen) == wanted
    # Stage 3 ran again with the pin: the stored result, the list and the wire all follow.
    stored = json.loads(scene.bendit.result_json)
    assert stored["rods"][0]["templates"][0]["type"] == wanted
    assert scene.bendit.templates[0].type == wanted
    assert [s["name"] for s in stored["stages"]] == ["input", "material", "generic", "fabricable"]
    after = [p.co[:3] for p in bpy.data.objects["finger.finger.0.wire"].data.splines[0].points]
    assert after != before
    assert_close(after, stored["rods"][0]["rest_points"], 1e-7)
    assert sum(1 for ob in scene.objects if ob.bendit.result_of) == 3  # replaced, not added


def _cables_state(scene: bpy.types.Scene) -> tuple:
    return (len(scene.bendit.cables), sorted(bpy.data.objects.keys()))


@pytest.mark.parametrize("bad", [{"offset": (0, 0)}, {"anchor_location": (0, 0)}, {"anchor_size": -1.0},
                                 {"guides": [("finger.finger.0", 0.5, (0, 1))]}, {"guides": ["finger.finger.0"]},
                                 # text, which float() had read: "000" was the offset (0, 0, 0)
                                 {"offset": "000"}, {"anchor_location": (0, "0.01", 0)},
                                 {"guides": [("finger.finger.0", 0.5, ("0", 0, 0))]}, {"offset": (True, 0, 0)}])
def test_add_cable_refuses_malformed_vectors_before_any_change(bad):
    scene = ex.finger()
    before = _cables_state(scene)
    with pytest.raises(ValueError):
        bb.add_cable(scene, "finger.finger.0", 1.0, **bad)
    assert _cables_state(scene) == before
    bb.scene_to_spec(scene)  # still a valid scene (a half-added cable had no anchor)


def test_a_guide_given_without_offset_is_on_the_centreline():
    scene = ex.finger()
    name = bb.add_cable(scene, "finger.finger.0", 1.0, guides=[("finger.finger.0", 0.5)])
    (cable,) = [c for c in bb.scene_to_spec(scene)["cables"] if c["name"] == name]
    assert cable["guides"] == [{"rod": "finger.finger.0", "s": 0.5}]


def test_add_guide_without_a_picked_wire_changes_nothing():
    scene = ex.finger()
    scene.bendit.cable_index, scene.bendit.rod_index = 0, -1
    with pytest.raises(RuntimeError, match="Pick a wire"):
        bpy.ops.bendit.add_guide()
    assert len(scene.bendit.cables[0].guides) == 2


@pytest.mark.parametrize("mass", [0.0, -1.0, float("nan"), float("inf")])
def test_add_mass_refuses_what_is_not_a_positive_finite_mass(mass):
    scene = ex.finger()
    before = sorted(bpy.data.objects.keys())
    with pytest.raises(ValueError, match="finite number > 0"):
        bb.add_mass(scene, (0.05, 0, 0), mass)
    assert sorted(bpy.data.objects.keys()) == before


@pytest.mark.parametrize("not_a_result", [{}, {"bendit_result": 1}, [], {"bendit_spec": 1, "rods": []}])
def test_apply_result_refuses_what_is_not_a_result(not_a_result):
    scene = ex.finger()
    bb.apply_result(scene, _fake_result(scene))
    stored, objects = scene.bendit.result_json, sorted(bpy.data.objects.keys())
    with pytest.raises(ValueError, match="Not a Bend-It result"):
        bb.apply_result(scene, not_a_result)
    assert (scene.bendit.result_json, sorted(bpy.data.objects.keys())) == (stored, objects)


def test_masses_and_anchors_hanging_from_a_moving_rig_are_read_at_the_start_frame():
    scene = ex.empty_scene()
    rig = ex.chain_rig(scene, "B", [(0, 0, 0), (0.02, 0, 0), (0.04, 0, 0)])
    for frame, (location, turn) in ((1, ((0, 0, 0), 0.0)), (20, ((0, 0.1, 0), 3.0))):
        rig.location, rig.rotation_euler = location, (0, 0, turn)
        rig.keyframe_insert("location", frame=frame)
        rig.keyframe_insert("rotation_euler", frame=frame)
    scene.frame_start, scene.frame_end = 1, 20
    scene.frame_set(1)
    (rod,) = bb.wire_from_bones([rig], scene=scene)
    bb.add_mass(scene, (0.03, 0, 0), 0.01).parent = rig
    bb.add_cable(scene, rod, 1.0, anchor_location=(-0.01, 0, 0), name="c")
    scene.bendit.cables[0].anchor.parent = rig
    at_start = bb.scene_to_spec(scene, validate=False)
    scene.frame_set(20)
    shown = bb.scene_to_spec(scene, validate=False)
    assert shown["masses"] == at_start["masses"] and shown["masses"][0]["s"] == pytest.approx(0.75)
    assert_close(shown["cables"][0]["anchor"], [-0.01, 0, 0], 1e-7)
    assert shown["cables"][0]["anchor_box"] == at_start["cables"][0]["anchor_box"]


@pytest.mark.parametrize(("call", "message"), [
    (lambda s: bb.add_marker(s, "finger.finger.0", "x"), "s: must be a number"),
    (lambda s: bb.add_marker(s, "finger.finger.0", 1.5), r"s: must be in \[0, 1\]"),
    (lambda s: bb.add_marker(s, "finger.finger.0", 1.0, armature="rig", bone="a"), "armature must be an object"),
    (lambda s: bb.add_marker(s, "finger.finger.0", 1.0, name=""), "name: must be a non-empty name"),
    (lambda s: bb.add_marker("Scene", "finger.finger.0", 1.0), "scene must be a bpy.types.Scene"),
    (lambda s: bb.add_cable("Scene", "finger.finger.0", 1.0), "scene must be a bpy.types.Scene"),
    (lambda s: bb.add_cable(s, "finger.finger.0", 1.0, name=""), "name: must be a non-empty name"),
    (lambda s: bb.add_cable(s, "finger.finger.0", "1"), "s: must be a number"),
    (lambda s: bb.add_mass("Scene", (0.05, 0, 0), 0.01), "scene must be a bpy.types.Scene"),
    (lambda s: bb.add_mass(s, (0.05, 0, 0), 0.01, name=""), "name: must be a non-empty name"),
    (lambda s: bb.add_mass(s, (0.05, "0", 0), 0.01), "location: needs 3 finite numbers"),
    (lambda s: bb.add_mass(s, (0.05, 0, 0), "0.01"), "mass: must be a number"),
])
def test_marker_cable_and_mass_arguments_of_the_wrong_kind_are_named_and_leave_no_data(call, message):
    scene = ex.finger()
    state = (len(scene.bendit.markers), len(scene.bendit.cables), sorted(bpy.data.objects.keys()))
    with pytest.raises(ValueError, match=message):
        call(scene)
    assert (len(scene.bendit.markers), len(scene.bendit.cables), sorted(bpy.data.objects.keys())) == state


def test_swapping_in_an_alternative_renames_its_line_in_the_list():
    scene = ex.finger()
    bb.apply_result(scene, _fake_result(scene))
    item = scene.bendit.templates[0]
    alternative = next(i for i, a in enumerate(item.alternatives) if a.type != item.type)
    wanted = item.alternatives[alternative].type
    old = item.type
    assert bb.choose_template_alternative(scene, 0, alternative) == wanted
    item = scene.bendit.templates[0]
    assert item.type == wanted and f" {wanted} " in item.name and f" {old} " not in item.name


def test_a_missing_dependency_is_named_apart_from_a_missing_core():
    from bendit.blender import core

    dependency = core._missing(ImportError("No module named 'numpy'", name="numpy"))
    assert "'numpy'" in str(dependency) and "dev_build" not in str(dependency)
    native = core._missing(ImportError("No module named 'bendit._native'", name="bendit._native"))
    assert "dev_build.sh" in str(native)
