"""A user template with a ``coil`` (docs/templates.md) is made as the built-in coils are: the
result judges its wire with the coil as its chord, lists it in the embedded spec's rods[*].coils
(which validates, and simulates to a fabricable wire), and export writes it as a coil row."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from bendit.cli import main
from bendit.fabrication.coils import is_coil_entry
from bendit.pipeline import design_spec, simulate_spec
from bendit.spec import validate_spec
from bendit.templates import database

SPEC = json.loads((Path(__file__).parent / "data" / "minimal_finger.json").read_text())
# T10's shape under another name: a straight lead, three turns of radius R and pitch p, a tail.
UCOIL = {"name": "UCOIL", "params": [
    {"name": "w", "lower": "0", "upper": "0.4*l", "initial": "0.1*l", "kind": "fixed", "levels": 3},
    {"name": "R", "lower": "max(0.1*l, 2*r)", "upper": "0.15*l", "initial": "0.1*l", "kind": "fixed", "levels": 2},
    {"name": "p", "lower": "2.5*r", "upper": "l/4", "initial": "2.5*r", "kind": "tunable", "levels": 3}],
    "vertices": [["0", "0"], ["w", "0"], ["w + 3*p", "0"], ["l", "0"]],
    "coil": {"segment": 1, "radius": "R", "turns": "3", "pitch": "p"},
    "constraints": [{"expr": "l - w - 3*p - l/20", "message": "fit"}], "max_samples": 6}
COIL_FIELDS = ("radius", "turns", "pitch")


@pytest.fixture(scope="module")
def designed(tmp_path_factory) -> dict:
    """The finger with UCOIL pinned in slot 1, on a small database in a fresh cache (fast)."""
    mp = pytest.MonkeyPatch()
    mp.setenv("BENDIT_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    real = database.load_database
    mp.setattr(database, "load_database", lambda material, machine, progress=None, **_: real(
        material, machine, progress, generic_levels=(3, 5, 5), max_per_template=4))
    spec = copy.deepcopy(SPEC)
    spec["options"] = {"max_iterations": 60, "user_templates": [UCOIL],
                       "template_pins": [{"rod": "finger", "slot": 1, "type": "UCOIL"}]}
    try:
        yield design_spec(spec, threads=1)
    finally:
        mp.undo()


def _coil_entry(result: dict) -> dict:
    return next(t for t in result["rods"][0]["templates"] if t["type"] == "UCOIL")


def test_a_pinned_user_coil_is_fabricable_with_its_helix_as_the_chord(designed):
    assert designed["summary"]["fabricable"] is True, designed["notes"]
    assert all(name in _coil_entry(designed)["params"] for name in COIL_FIELDS)


def test_the_embedded_spec_lists_the_user_coil_and_validates(designed):
    entry = _coil_entry(designed)
    coils = designed["spec"]["rods"][0]["coils"]
    assert [(c["type"], c["s_start"], c["s_end"]) for c in coils] == [("UCOIL", entry["s_start"], entry["s_end"])]
    assert coils[0]["params"] == {k: entry["params"][k] for k in COIL_FIELDS}
    assert validate_spec(designed["spec"]) == []


def test_simulating_the_embedded_spec_keeps_the_coil_and_the_wire_fabricable(designed):
    again = simulate_spec(designed["spec"], threads=1)
    assert again["summary"]["fabricable"] is True, again["notes"]
    assert [t["type"] for t in again["rods"][0]["templates"]] == ["UCOIL"]


def _coil_rows(tmp_path: Path, result: dict) -> list[str]:
    path = tmp_path / "result.json"
    path.write_text(json.dumps(result))
    assert main(["export", str(path), "--format", "lra", "-o", f"{tmp_path}/out/"]) == 0
    return [row for row in (tmp_path / "out" / "finger.csv").read_text().splitlines() if ",coil," in row]


def test_export_writes_the_user_coil_as_a_coil_row(designed, tmp_path):
    rows = _coil_rows(tmp_path, designed)
    assert len(rows) == 1 and "coil by hand (UCOIL)" in rows[0]


def test_validation_refuses_a_coil_type_that_is_no_coil_template(designed):
    spec = copy.deepcopy(designed["spec"])
    spec["rods"][0]["coils"][0]["type"] = "U_bump"
    assert any(p.startswith("rods[0].coils[0].type: must be one of") and '"UCOIL"' in p
               for p in validate_spec(spec))
    del spec["options"]["user_templates"][0]["coil"]  # UCOIL no longer a coil, nor a valid type
    spec["rods"][0]["coils"][0]["type"] = "UCOIL"
    assert any(p.startswith("rods[0].coils[0].type: must be one of") for p in validate_spec(spec))


def test_validation_refuses_a_user_template_without_a_coil_whose_params_read_as_one():
    lookalike = copy.deepcopy(UCOIL)
    del lookalike["coil"]
    for param, name in zip(lookalike["params"], COIL_FIELDS, strict=True):
        param["name"] = name
    lookalike["vertices"] = [["0", "0"], ["radius", "0"], ["radius + 3*pitch", "0"], ["l", "0"]]
    lookalike["constraints"] = [{"expr": "l - radius - 3*pitch - l/20", "message": "fit"}]
    spec = copy.deepcopy(SPEC)
    spec["options"] = {"user_templates": [lookalike]}
    assert any(p.startswith("options.user_templates[0].params: parameters named radius, turns and pitch")
               for p in validate_spec(spec))


@pytest.mark.parametrize(("entry", "coil"), [
    ({"type": "T10", "params": {}}, True),  # a built-in coil: rod_coils says what it lacks
    ({"type": "UCOIL", "params": {"radius": 0.003, "turns": 3.0, "pitch": 0.002, "theta": 0.0}}, True),
    ({"type": "UCOIL", "params": {"w": 0.01}}, False),  # a user template without a coil
    ({"type": "T2", "params": {"radius": 0.003, "turns": 3.0, "pitch": 0.002}}, False),  # a built-in non-coil
])
def test_a_coil_entry_is_a_built_in_coil_or_a_user_type_with_the_coil_fields(entry, coil):
    assert is_coil_entry(entry) is coil
