"""A spec's own templates (``options.user_templates``, docs/templates.md): validated with the
spec, in the database of its design, pinned and placed like a built-in, registered only for that
design, and kept in the result's embedded spec."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from bendit.pipeline import design_spec, refine_spec, simulate_spec
from bendit.spec import validate_spec
from bendit.templates import database, get_template

SPEC = json.loads((Path(__file__).parent / "data" / "minimal_finger.json").read_text())
# One bump, a flat-topped square wave: fabricable for any h between d_min and h_max.
BUMP = {"name": "U_bump", "params": [
    {"name": "h", "lower": "d_min", "upper": "h_max", "initial": "d_min", "kind": "tunable", "levels": 4}],
    "vertices": [["0", "0"], ["0.3*l", "0"], ["0.3*l", "h"], ["0.65*l", "h"], ["0.65*l", "0"], ["l", "0"]],
    "thetas": ["0", "pi"]}


SPEC_D_MIN = 0.007  # machine_defaults at r = 0.5 mm


def _with(**options) -> dict:
    spec = copy.deepcopy(SPEC)
    spec["options"] = {"max_iterations": 40, **options}
    return spec


def _small_database(mp: pytest.MonkeyPatch, cache: Path) -> None:
    """Designs use a small database in a fresh cache: the default one takes 40 s to build."""
    mp.setenv("BENDIT_CACHE_DIR", str(cache))
    real = database.load_database
    mp.setattr(database, "load_database", lambda material, machine, progress=None, **_: real(
        material, machine, progress, generic_levels=(3, 5, 5), max_per_template=4))


@pytest.fixture
def small_database(tmp_path, monkeypatch):
    _small_database(monkeypatch, tmp_path)
    return tmp_path


@pytest.fixture(scope="module")
def pinned(tmp_path_factory) -> dict:
    mp = pytest.MonkeyPatch()
    _small_database(mp, tmp_path_factory.mktemp("cache"))
    try:
        yield design_spec(_with(user_templates=[BUMP], template_pins=[
            {"rod": "finger", "slot": 0, "type": "U_bump"}]))
    finally:
        mp.undo()


def test_a_pinned_user_template_is_placed_and_fabricable(pinned):
    templates = pinned["rods"][0]["templates"]
    assert templates[0]["type"] == "U_bump"
    assert pinned["summary"]["fabricable"] is True
    assert templates[0]["params"]["h"] >= SPEC_D_MIN - 1e-12  # its own bounds held it


def test_the_registry_is_as_it_was_after_the_design(pinned):
    with pytest.raises(KeyError, match="unknown template 'U_bump'"):
        get_template("U_bump")


def test_the_result_spec_keeps_the_definitions_and_simulates_to_the_design(pinned):
    spec = pinned["spec"]
    assert spec["options"]["user_templates"][0]["name"] == "U_bump"
    assert validate_spec(spec) == []
    again = simulate_spec(spec)
    for pose, redo in zip(pinned["poses"], again["poses"], strict=True):
        for name, x in pose["markers"].items():
            assert np.linalg.norm(np.subtract(redo["markers"][name], x)) < 1e-7


def test_refining_a_result_pins_its_user_template_again(pinned, small_database):
    refined = refine_spec(pinned, [{"rod": "finger", "slot": 0, "type": "U_bump"}])
    assert refined["rods"][0]["templates"][0]["type"] == "U_bump"


def test_the_user_database_has_its_own_file(small_database):
    design_spec(_with(stages=["material", "fabricable"], user_templates=[BUMP]))
    plain = design_spec(_with(stages=["material", "fabricable"]))
    files = sorted(p.name for p in small_database.glob("*.bdb"))
    assert len(files) == 2, files  # one with U_bump, one without: neither rebuilt over the other
    assert all(t["type"] != "U_bump" for t in plain["rods"][0]["templates"])


@pytest.mark.parametrize(("change", "path", "message"), [
    ({"user_templates": [{**BUMP, "vertices": [["0", "0"], ["0.9*l", "0"]]}]},
     "options.user_templates[0]", "template U_bump: vertices must run from"),
    ({"user_templates": [{**BUMP, "params": [{**BUMP["params"][0], "upper": "d_min / 2"}]}]},
     "options.user_templates[0]", "lower 0.35 > upper 0.175"),
    ({"user_templates": ["U_bump"]}, "options.user_templates[0]", "must be an object"),
    ({"user_templates": [{**BUMP, "name": "T3"}]}, "options.user_templates[0].name", "a built-in"),
    ({"user_templates": [BUMP, BUMP]}, "options.user_templates[1].name", "duplicate user template name"),
    # validate had passed it; design refused it with no JSON path (audit)
    ({"user_templates": [{**BUMP, "generic": True}]}, "options.user_templates[0].generic", "only the built-in TG"),
    ({"template_pins": [{"rod": "finger", "slot": 0, "type": "U_bump"}]}, "options.template_pins[0].type",
     "the built-ins and options.user_templates"),
])
def test_a_spec_with_an_unusable_user_template_names_the_field(change, path, message):
    problems = validate_spec(_with(**change))
    assert any(p.startswith(f"{path}: ") and message in p for p in problems), problems


def test_vertices_without_a_value_name_the_template_and_where():
    from bendit.templates import TemplateError
    from bendit.templates.definition import TemplateDef

    holed = TemplateDef({**BUMP, "vertices": [["0", "0"], ["0.3*l", "0"], ["0.3*l", "h + 0*sqrt(h - 0.02)"],
                                              ["0.65*l", "h"], ["0.65*l", "0"], ["l", "0"]]})
    assert holed.vertices({"h": 0.03}, 0.02).shape == (6, 2)
    with pytest.raises(TemplateError, match=r"template U_bump: its vertices have no value at h = 0\.01 \("):
        holed.vertices({"h": 0.01}, 0.02)
