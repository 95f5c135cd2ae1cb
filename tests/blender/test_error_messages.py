"""Script mistakes and failed exports read as what went wrong, not as Python errors."""

from __future__ import annotations

import json

import example_scenes as ex
import pytest
from bendit import blender as bb


def test_a_failed_export_says_what_the_command_said(tmp_path):
    # It had read "bendit servo failed with status 2 (see the console)".
    finger = ex.finger()
    finger.bendit.result_json = json.dumps({"bendit_result": 1, "rods": []})
    with pytest.raises(RuntimeError, match=r"bendit servo failed with status 2: spec: missing \(a result"):
        bb.export_servo(finger, str(tmp_path / "servo.csv"))


def test_a_spec_saved_into_a_missing_folder_makes_it(tmp_path):
    # It had raised a FileNotFoundError naming a hidden temporary file.
    path = tmp_path / "new" / "folder" / "spec.json"
    assert bb.save_spec(ex.finger(), str(path)) == str(path)
    assert json.loads(path.read_text(encoding="utf-8"))["bendit_spec"] == 1


@pytest.mark.parametrize("template, alternative, message", [
    ("0", 0, "template: must be an index .* got '0'"), (0, 1.0, "alternative: must be an index .* got 1.0"),
    (True, 0, "template: must be an index .* got True")])
def test_template_and_alternative_must_be_indices(template, alternative, message):
    with pytest.raises(ValueError, match=message):
        bb.choose_template_alternative(ex.finger(), template, alternative)


def test_a_template_index_out_of_range_is_named_with_the_range():
    # It had read "Pick a template first", naming neither the index nor the templates there are.
    finger = ex.finger()
    with pytest.raises(ValueError, match=r"No template 99: there are no templates \(run Design first\)"):
        bb.choose_template_alternative(finger, 99, 0)
    template = {"type": "T3", "s_start": 0.2, "s_end": 0.4, "score": 0.01,
                "alternatives": [{"type": "T7", "score": 0.02}]}
    rod = bb.scene_to_spec(finger)["rods"][0]
    rods = [{"name": rod["name"], "rest_points": rod["points"], "templates": [template]}]
    bb.apply_result(finger, {"bendit_result": 1, "spec": {}, "poses": [], "rods": rods})
    with pytest.raises(ValueError, match="No template 99: templates are 0 to 0"):
        bb.choose_template_alternative(finger, 99, 0)
    with pytest.raises(ValueError, match="has no alternative 5: alternatives are 0 to 0"):
        bb.choose_template_alternative(finger, 0, 5)


def test_a_result_whose_rods_are_not_objects_is_named():
    # It had raised "TypeError: string indices must be integers".
    with pytest.raises(ValueError, match="Not a usable Bend-It result: rods\\[0\\] is 'x', not a rod object"):
        bb.apply_result(ex.finger(), {"bendit_result": 1, "rods": ["x"], "spec": {}})
