"""The spec layer: every bad input names its JSON path, in the API and on the command line."""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bendit.spec import SpecError, load_spec, machine_defaults, normalize_spec, validate_spec

DATA = Path(__file__).parent / "data"
MINIMAL = DATA / "minimal_finger.json"
ADDON = Path(__file__).resolve().parents[1] / "addon"

Mutation = Callable[[dict[str, Any]], None]


def minimal_spec() -> dict[str, Any]:
    return json.loads(MINIMAL.read_text())


def _locate(spec: dict[str, Any], dotted: str) -> tuple[Any, Any]:
    """The container and key of ``dotted`` ("rods.0.points"); integer parts index arrays."""
    parts: list[Any] = [int(p) if p.lstrip("-").isdigit() else p for p in dotted.split(".")]
    container: Any = spec
    for part in parts[:-1]:
        container = container[part]
    return container, parts[-1]


def put(dotted: str, value: Any) -> Mutation:
    def mutate(spec: dict[str, Any]) -> None:
        container, key = _locate(spec, dotted)
        container[key] = copy.deepcopy(value)

    return mutate


def drop(dotted: str) -> Mutation:
    def mutate(spec: dict[str, Any]) -> None:
        container, key = _locate(spec, dotted)
        del container[key]

    return mutate


def chain(*mutations: Mutation) -> Mutation:
    def mutate(spec: dict[str, Any]) -> None:
        for mutation in mutations:
            mutation(spec)

    return mutate


NAIL = {"name": "nail", "points": [[0.1, 0, 0], [0.12, 0, 0]]}
JOINT = {"a": {"rod": "finger", "end": "end"}, "b": {"rod": "nail", "end": "start"}}
SERVO = {"channel": 0, "spool_radius": 0.008}
with_nail = put("rods", [minimal_spec()["rods"][0], NAIL])
with_joint = chain(with_nail, put("joints", [JOINT]))
with_servo = put("servos", {"flexor": SERVO})

# (id, mutation of the minimal spec, JSON path of the problem, stable fragment of its message)
BAD_CASES: list[tuple[str, Mutation, str, str]] = [
    # structure: missing, wrong type, unknown, non-finite
    ("missing_radius", drop("material.radius"), "material.radius", "missing"),
    ("missing_poses", drop("poses"), "poses", "missing"),
    ("missing_anchor", drop("cables.0.anchor"), "cables[0].anchor", "missing"),
    ("root_field_typo", put("marker", []), "marker", "unknown field (did you mean 'markers'?)"),
    ("unknown_option", put("options", {"frobnicate": 1}), "options.frobnicate", "unknown field"),
    ("option_typo", put("options", {"max_iteration": 9}), "options.max_iteration",
     "unknown field (did you mean 'max_iterations'?)"),
    ("unknown_in_guide", put("cables.0.guides.0.ofset", [0, 0, 0]), "cables[0].guides[0].ofset",
     "unknown field"),
    ("bool_is_not_a_number", put("material.radius", True), "material.radius",
     "must be a number, got bool"),
    ("string_coordinate", put("rods.0.points.1", [0, "x", 0]), "rods[0].points[1][1]",
     "must be a number, got string"),
    ("null_points", put("rods.0.points", None), "rods[0].points", "must be an array, got null"),
    ("material_is_array", put("material", []), "material", "must be an object, got array"),
    ("nan_in_gravity", put("gravity", [0, 0, math.nan]), "gravity[2]", "must be finite"),
    ("inf_modulus", put("material.youngs_modulus", math.inf), "material.youngs_modulus",
     "must be finite"),
    ("nan_target", put("poses.0.targets.tip", [math.nan, 0, 0]), "poses[0].targets.tip[0]",
     "must be finite"),
    ("short_vector", put("gravity", [0, -9.81]), "gravity", "must be 3 numbers, got 2"),
    # a target this far out overflowed the marker error to inf: the result could not be written
    ("far_target", put("poses.0.targets.tip", [1e308, 0, 0]), "poses[0].targets.tip[0]",
     "must be within ±1000 m of the origin"),
    ("far_point", put("rods.0.points.1", [0, 2e3, 0]), "rods[0].points[1][1]", "within ±1000 m"),
    ("far_anchor", put("cables.0.anchor", [0, 0, -1e4]), "cables[0].anchor[2]", "within ±1000 m"),
    ("long_offset", put("cables.0.attach.offset", [0, 0, 0, 0]), "cables[0].attach.offset",
     "must be 3 numbers, got 4"),
    ("spec_version", put("bendit_spec", 2), "bendit_spec", "must be 1"),
    ("spec_version_bool", put("bendit_spec", True), "bendit_spec", "must be 1"),
    ("empty_name", put("rods.0.name", ""), "rods[0].name", "must not be empty"),
    ("no_poses", put("poses", []), "poses", "needs at least 1 pose"),
    # geometry
    ("one_point", put("rods.0.points", [[0, 0, 0]]), "rods[0].points", "needs at least 2 points"),
    ("duplicate_point",
     put("rods.0.points", [[0, 0, 0], [0.045, 0, 0], [0.045, 0, 0], [0.1, 0, 0]]),
     "rods[0].points[2]", "duplicate of point 1 (zero-length segment)"),
    ("fold_back", put("rods.0.points", [[0, 0, 0], [0.045, 0, 0], [0.02, 0, 0]]),
     "rods[0].points[1]", "the wire turns back on itself here"),
    ("segment_zero", put("rods.0.segment_length", 0), "rods[0].segment_length", "must be > 0"),
    ("segment_too_long", put("rods.0.segment_length", 0.08), "rods[0].segment_length",
     "must be <= half the rod length (0.05 m)"),
    ("corner_angle", put("rods.0.corner_angle_deg", 200), "rods[0].corner_angle_deg",
     "must be in [0, 180]"),
    ("duplicate_rod_name", put("rods", [minimal_spec()["rods"][0]] * 2), "rods[1].name",
     "duplicate rod name 'finger'"),
    # material
    ("zero_radius", put("material.radius", 0), "material.radius", "must be > 0"),
    ("negative_radius", put("material.radius", -0.001), "material.radius", "must be > 0"),
    ("negative_modulus", put("material.youngs_modulus", -1), "material.youngs_modulus",
     "must be > 0"),
    ("zero_shear", put("material.shear_modulus", 0), "material.shear_modulus", "must be > 0"),
    # references
    ("support_rod", put("supports.0.rod", "fingr"), "supports[0].rod", "unknown rod 'fingr'"),
    ("load_rod", put("loads", [{"rod": "x", "s": 1, "force": [0, 0, -1]}]), "loads[0].rod",
     "unknown rod 'x'"),
    ("mass_rod", put("masses", [{"rod": "x", "s": 1, "mass": 0.01}]), "masses[0].rod",
     "unknown rod 'x'"),
    ("attach_rod", put("cables.0.attach.rod", "x"), "cables[0].attach.rod", "unknown rod 'x'"),
    ("guide_rod", put("cables.0.guides.1.rod", "x"), "cables[0].guides[1].rod", "unknown rod 'x'"),
    ("marker_rod", put("markers.0.rod", "x"), "markers[0].rod", "unknown rod 'x'"),
    ("joint_rod", chain(with_joint, put("joints.0.b.rod", "nial")), "joints[0].b.rod",
     "unknown rod 'nial'"),
    ("target_marker", put("poses.0.targets", {"tpi": [0, 0, 0]}), "poses[0].targets.tpi",
     "unknown marker 'tpi'"),
    ("tension_cable", put("poses.1.tensions", {"flexr": 1.0}), "poses[1].tensions.flexr",
     "unknown cable 'flexr'"),
    ("servo_cable", put("servos", {"flexr": SERVO}), "servos.flexr", "unknown cable 'flexr'"),
    ("pin_rod", put("options", {"template_pins": [{"rod": "x", "slot": 0, "type": "T3"}]}),
     "options.template_pins[0].rod", "unknown rod 'x'"),
    ("pose_load_rod", put("poses.0.loads", [{"rod": "x", "s": 0.5, "force": [0, 0, 0]}]),
     "poses[0].loads[0].rod", "unknown rod 'x'"),
    # arc-length fractions, tensions, masses
    ("guide_s", put("cables.0.guides.1.s", 1.5), "cables[0].guides[1].s", "must be in [0, 1]"),
    ("support_s", put("supports.0.s", -0.1), "supports[0].s", "must be in [0, 1]"),
    ("negative_tension", put("poses.1.tensions.flexor", -1), "poses[1].tensions.flexor",
     "must be >= 0"),
    ("negative_max_tension", put("cables.0.max_tension", -1), "cables[0].max_tension",
     "must be >= 0"),
    ("over_max_tension", put("poses.0.tensions.flexor", 20), "poses[0].tensions.flexor",
     "exceeds the cable's max_tension (10 N)"),
    ("negative_mass", put("masses", [{"rod": "finger", "s": 1, "mass": -1}]), "masses[0].mass",
     "must be >= 0"),
    # supports and joints
    ("no_supports", drop("supports"), "(root)", "no supports: the wire has no equilibrium"),
    ("empty_supports", put("supports", []), "(root)", "no supports: the wire has no equilibrium"),
    ("support_type", put("supports.0.type", "weld"), "supports[0].type",
     'must be one of "clamp", "pin"'),
    ("unheld_rod", with_nail, "rods[1]", "rod 'nail' is not held"),
    ("joint_end", chain(with_joint, put("joints.0.a.end", "middle")), "joints[0].a.end",
     'must be one of "start", "end"'),
    ("joint_gap", chain(with_joint, put("rods.1.points", [[0.2, 0, 0], [0.3, 0, 0]])),
     "joints[0]", "are 0.1 m apart (must coincide within 1e-06 m)"),
    ("self_joint", chain(with_joint, put("joints.0.b", {"rod": "finger", "end": "end"})),
     "joints[0]", "joins the end of rod 'finger' to itself"),
    ("joint_fold_back", chain(with_joint, put("rods.1.points", [[0.1, 0, 0], [0.08, 0, 0]])),
     "joints[0]", "rods 'finger' and 'nail' leave the joint in the same direction"),
    # cables
    ("anchor_box_inverted", put("cables.0.anchor_box", [[0, -0.005, -0.01], [-0.02, 0.005, 0]]),
     "cables[0].anchor_box", "lo must be <= hi (axis x)"),
    ("anchor_box_one_corner", put("cables.0.anchor_box", [[0, 0, 0]]), "cables[0].anchor_box",
     "needs exactly 2 corners"),
    ("anchor_outside_box", put("cables.0.anchor", [0.05, 0, 0]), "cables[0].anchor",
     "outside anchor_box"),
    ("coil_backwards", put("rods.0.coils", [{"type": "T9", "s_start": 0.5, "s_end": 0.4,
                                           "params": {"radius": 0.002, "turns": 4, "pitch": 0.0015}}]),
     "rods[0].coils[0]", "s_start must be < s_end"),
    ("coils_overlap", put("rods.0.coils", [{"type": "T9", "s_start": 0.1, "s_end": 0.4,
                                            "params": {"radius": 0.002, "turns": 4, "pitch": 0.0015}},
                                           {"type": "T10", "s_start": 0.3, "s_end": 0.6,
                                            "params": {"radius": 0.003, "turns": 3, "pitch": 0.0015}}]),
     "rods[0].coils[1]", "overlaps coil 0"),
    ("coil_type", put("rods.0.coils", [{"type": "T3", "s_start": 0.1, "s_end": 0.4,
                                        "params": {"radius": 0.002, "turns": 4, "pitch": 0.0015}}]),
     "rods[0].coils[0].type", "must be one of"),
    ("anchor_at_guide", chain(put("cables.0.anchor", [0.03, 0, -0.004]),
                              put("cables.0.anchor_box", [[0, -0.005, -0.01], [0.04, 0.005, 0]])),
     "cables[0].guides[0]", "at the same point as anchor: the cable between them has no length"),
    ("guides_together", put("cables.0.guides.1.s", 0.3), "cables[0].guides[1]",
     "at the same point as guides[0]"),
    ("anchor_at_attach", chain(put("cables.0.guides", []), put("cables.0.anchor", [0.1, 0, -0.004]),
                               put("cables.0.anchor_box", [[0, -0.005, -0.01], [0.2, 0.005, 0]])),
     "cables[0].attach", "at the same point as anchor"),
    ("duplicate_cable", put("cables", [minimal_spec()["cables"][0]] * 2), "cables[1].name",
     "duplicate cable name 'flexor'"),
    # servos
    ("servo_range", chain(with_servo, put("servos.flexor.min_us", 2000)), "servos.flexor.max_us",
     "must be > min_us (2000)"),
    ("servo_neutral", chain(with_servo, put("servos.flexor.neutral_us", 900)),
     "servos.flexor.neutral_us", "must be in [min_us, max_us]"),
    ("servo_direction", chain(with_servo, put("servos.flexor.direction", 0)),
     "servos.flexor.direction", "must be one of -1, 1"),
    ("servo_channel", chain(with_servo, put("servos.flexor.channel", 1.5)),
     "servos.flexor.channel", "must be an integer"),
    ("servo_shared_channel",  # servo had refused it; validate let it pass
     chain(put("cables", [minimal_spec()["cables"][0], {**minimal_spec()["cables"][0], "name": "extensor"}]),
           put("servos", {"flexor": SERVO, "extensor": SERVO})),
     "servos.extensor.channel", "channel 0 is already used by servos.flexor"),
    ("servo_spool", chain(with_servo, put("servos.flexor.spool_radius", 0)),
     "servos.flexor.spool_radius", "must be > 0"),
    ("servo_missing_channel", chain(with_servo, drop("servos.flexor.channel")),
     "servos.flexor.channel", "missing"),
    # options
    ("stage_order", put("options", {"stages": ["generic", "material"]}), "options.stages",
     "in the order material, generic, fabricable"),
    ("stage_repeat", put("options", {"stages": ["material", "material"]}), "options.stages",
     "at most once"),
    # A template stage without Stage 1 had run nothing but the input baseline, exit 0.
    ("stage_generic_alone", put("options", {"stages": ["generic"]}), "options.stages",
     "generic needs material before it"),
    ("stage_fabricable_alone", put("options", {"stages": ["fabricable"]}), "options.stages",
     "fabricable needs material before it"),
    ("stage_unknown", put("options", {"stages": ["material", "magic"]}), "options.stages[1]",
     "must be one of"),
    ("max_iterations_zero", put("options", {"max_iterations": 0}), "options.max_iterations",
     "must be in (0, 2147483647]"),
    ("max_iterations_float", put("options", {"max_iterations": 10.5}), "options.max_iterations",
     "must be an integer"),
    ("tolerance_zero", put("options", {"tolerance": 0}), "options.tolerance", "must be > 0"),
    ("sparsity_alpha", put("options", {"sparsity_alpha": 2}), "options.sparsity_alpha",
     "must be > 2"),
    ("stress_limit", put("options", {"stress_limit": 0}), "options.stress_limit",
     "must be in (0, 1]"),
    # Stage 1 softens to no less than 1e-3 of the round wire: a factor of 1 or more labels nothing
    ("label_threshold", put("options", {"label_threshold": 1}), "options.label_threshold",
     "must be in (0, 0.99]"),
    ("threads_zero", put("options", {"threads": 0}), "options.threads", "must be in [1, 1024]"),
    ("algorithm", put("options", {"algorithm": "newton"}), "options.algorithm",
     'must be one of "by_stage", "auto", "mma", "ccsaq", "slsqp"'),
    ("pin_type", put("options", {"template_pins": [{"rod": "finger", "slot": 0, "type": "T12"}]}),
     "options.template_pins[0].type", "must be one of"),
    ("pin_twice", put("options", {"template_pins": [{"rod": "finger", "slot": 1, "type": "T1"},
                                                    {"rod": "finger", "slot": 1, "type": "T2"}]}),
     "options.template_pins[1]", "pins the same slot as template_pins[0]"),
    # T5's straight s is at most 0.45 l: none on this machine (design had exited 2 at Stage 3)
    ("pin_empty_box", chain(put("machine", {"d_min": 0.010}),
                            put("options", {"template_pins": [{"rod": "finger", "slot": 0, "type": "T5"}]})),
     "options.template_pins[0].type", "T5 cannot be made on this machine: template T5: parameter s"),
    # a bad machine field is its own problem, not a crash of the pin check (alpha "x" had raised)
    ("pin_bad_alpha", chain(put("machine", {"alpha_max_deg": "x"}),
                            put("options", {"template_pins": [{"rod": "finger", "slot": 0, "type": "T5"}]})),
     "machine.alpha_max_deg", "must be a number"),
    # a user template whose box this machine empties (its database build had stopped the design)
    ("user_empty_box", chain(put("machine", {"d_min": 0.012}), put("options", {"user_templates": [
        {"name": "UB", "params": [{"name": "h", "lower": "d_min", "upper": "l/2", "initial": "d_min"}],
         "vertices": [["0", "0"], ["0.3*l", "0"], ["0.3*l", "h"], ["0.65*l", "h"], ["0.65*l", "0"],
                      ["l", "0"]]}]})),
     "options.user_templates[0]", "has no shapes on this machine: template UB: parameter h: lower 0.012"),
    # sizes whose machine defaults underflow or whose edges exhaust memory (simulate crashed)
    ("radius_denormal", put("material.radius", 5e-324), "material.radius", "must be >= 1e-06 m"),
    ("radius_tiny", put("material.radius", 5e-8), "material.radius", "must be >= 1e-06 m"),
    ("segment_tiny", put("rods.0.segment_length", 1e-8), "rods[0].segment_length",
     "gives 1e+07 edges over all rods; at most 20000"),
    # overflowing defaults had passed validate and stopped simulate with a traceback
    ("radius_huge", put("material.radius", 1e308), "material.radius", "must be <= 1 m"),
    ("radius_big", put("material.radius", 1.5), "material.radius", "must be <= 1 m"),
    # every vertex kept: 30,000 edges whatever the segment length (had built 30,000 nodes)
    ("kept_vertices", chain(put("rods.0.points", [[0.1 * k / 30000, 0.001 * (k % 2), 0] for k in range(30001)]),
                            put("rods.0.corner_angle_deg", 0), put("rods.0.segment_length", 0.01)),
     "rods[0].segment_length", "gives 3e+04 edges over all rods; at most 20000"),
    # beyond any wire's material: a stress ratio left double range and no result was written
    ("yield_tiny", put("material.yield_strength", 1e-300), "material.yield_strength",
     "must be from 1 to 1e+11"),
    ("modulus_tiny", put("material.youngs_modulus", 1e-300), "material.youngs_modulus",
     "must be from 1000 to 1e+13"),
    ("surrogate_name", put("rods.0.name", "\ud800"), "rods[0].name", "lone surrogate"),
    # machine
    ("machine_negative", put("machine", {"d_min": -0.001}), "machine.d_min", "must be > 0"),
    ("springback_type", put("machine", {"springback_table": 5}), "machine.springback_table",
     "must be a string or an array, got number"),
    ("springback_pair", put("machine", {"springback_table": [[90, 85, 1]]}),
     "machine.springback_table[0]", "must be 2 numbers, got 3"),
    ("gcode_axis", put("machine", {"gcode": {"feed_axis": "Q"}}), "machine.gcode.feed_axis",
     "must be one of"),
    ("gcode_unknown", put("machine", {"gcode": {"speed": 1}}), "machine.gcode.speed",
     "unknown field"),
]


def has_problem(lines: list[str], path: str, fragment: str) -> bool:
    prefix = f"{path}: "
    return any(line.startswith(prefix) and fragment in line[len(prefix):] for line in lines)


def run_validate(tmp_path: Path, text: str, *flags: str) -> subprocess.CompletedProcess[str]:
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(text)
    env = {**os.environ, "PYTHONPATH": str(ADDON)}
    return subprocess.run(
        [sys.executable, "-m", "bendit", "validate", str(spec_path), *flags],
        capture_output=True, text=True, env=env, timeout=120, check=False,
    )


@pytest.mark.parametrize(("mutation", "path", "fragment"),
                         [case[1:] for case in BAD_CASES], ids=[case[0] for case in BAD_CASES])
def test_bad_input_names_its_path(mutation: Mutation, path: str, fragment: str,
                                  tmp_path: Path) -> None:
    spec = minimal_spec()
    mutation(spec)
    problems = validate_spec(spec)
    assert has_problem(problems, path, fragment), problems

    # json.dumps writes NaN/Infinity, which Python's reader accepts: the validator must catch it.
    result = run_validate(tmp_path, json.dumps(spec))
    assert result.returncode == 2, result.stderr
    assert has_problem(result.stderr.splitlines(), path, fragment), result.stderr
    assert result.stdout == ""


def test_minimal_spec_is_valid() -> None:
    assert validate_spec(minimal_spec()) == []


def test_cli_accepts_minimal_spec(tmp_path: Path) -> None:
    result = run_validate(tmp_path, MINIMAL.read_text())
    assert (result.returncode, result.stdout, result.stderr) == (0, "ok\n", "")


def test_cli_quiet_prints_nothing_for_a_valid_spec(tmp_path: Path) -> None:
    result = run_validate(tmp_path, MINIMAL.read_text(), "--quiet")
    assert (result.returncode, result.stdout, result.stderr) == (0, "", "")


def test_cli_quiet_still_prints_problems(tmp_path: Path) -> None:
    spec = minimal_spec()
    del spec["material"]["radius"]
    result = run_validate(tmp_path, json.dumps(spec), "--quiet")
    assert result.returncode == 2
    assert "material.radius: missing" in result.stderr.splitlines()


def test_every_problem_is_reported_not_just_the_first() -> None:
    spec = minimal_spec()
    del spec["material"]["radius"]
    spec["supports"][0]["rod"] = "fingr"
    spec["poses"][1]["tensions"]["flexor"] = -1
    spec["options"] = {"frobnicate": True}
    problems = validate_spec(spec)
    assert "material.radius: missing" in problems
    assert "supports[0].rod: unknown rod 'fingr'" in problems
    assert "poses[1].tensions.flexor: must be >= 0" in problems
    assert "options.frobnicate: unknown field" in problems


def test_rods_joined_to_a_supported_rod_are_held() -> None:
    spec = minimal_spec()
    with_joint(spec)
    assert validate_spec(spec) == []


def test_a_junction_written_pairwise_is_the_junction_written_once() -> None:
    """Three ends meeting at one point, given as all three pairwise joints (one redundant) or
    as the same joint twice, solve as the junction with two joints: they share one node."""
    from bendit.pipeline import simulate_spec

    spec = minimal_spec()
    spec["rods"] += [NAIL, {"name": "spur", "points": [[0.1, 0, 0], [0.1, 0.02, 0]]}]
    spec["loads"] = [{"rod": "spur", "s": 1.0, "force": [0, 0, -0.05]}]
    spec["markers"].append({"name": "spur_tip", "rod": "spur", "s": 1.0})  # turns with the junction's stencils
    nail_spur = {"a": {"rod": "nail", "end": "start"}, "b": {"rod": "spur", "end": "start"}}
    spur_finger = {"a": {"rod": "spur", "end": "start"}, "b": {"rod": "finger", "end": "end"}}
    tips = []
    for joints in ([JOINT, nail_spur], [JOINT, nail_spur, spur_finger], [JOINT, JOINT, nail_spur]):
        spec["joints"] = joints
        tips.append([p["markers"]["spur_tip"] for p in simulate_spec(spec)["poses"]])
    assert tips[0][0] != [0.1, 0.02, 0.0]  # the load bends the wire
    for other in tips[1:]:  # the same equilibrium (to the solver's tolerance on a 4 mm deflection)
        assert math.dist(other[0], tips[0][0]) < 1e-7
    assert validate_spec({**spec, "joints": [JOINT, nail_spur, spur_finger]}) == []


def test_joint_within_tolerance_is_accepted() -> None:
    spec = minimal_spec()
    with_joint(spec)
    spec["rods"][1]["points"][0] = [0.1 + 5e-7, 0, 0]
    assert validate_spec(spec) == []


def test_all_extension_fields_validate() -> None:
    spec = minimal_spec()
    spec["rods"][0].update(segment_length=0.003, corner_angle_deg=20)
    spec["poses"][0]["loads"] = [{"rod": "finger", "s": 0.5, "force": [0, 0, -0.1]}]
    spec["servos"] = {"flexor": {"channel": 3, "spool_radius": 0.008, "neutral_us": 1500,
                                 "us_per_rad": 636.6, "min_us": 1000, "max_us": 2000,
                                 "direction": -1, "max_speed_rad_s": 5.0}}
    spec["options"] = {"max_iterations": 100, "tolerance": 1e-8, "cable_weight": 0,
                       "stages": ["material", "fabricable"], "sparsity_weight": 0.1,
                       "sparsity_alpha": 4, "stress_limit": 0.8, "threads": 4,
                       "algorithm": "slsqp", "label_threshold": 0.3,
                       "template_pins": [{"rod": "finger", "slot": 2, "type": "T11"}]}
    spec["machine"] = {"template_length": 0.02, "h_max": 0.04, "d_min": 0.007,
                       "alpha_max_deg": 120, "pin_radius": 0.003, "feed_speed": 0.02,
                       "bend_speed_deg_s": 90, "springback_table": [[90, 84], [45, 41.5]],
                       "gcode": {"feed_axis": "X", "bend_axis": "Z", "rotate_axis": "Y",
                                 "units_per_mm": 1, "units_per_deg": 1,
                                 "pin_up": "M106 P0 S1", "pin_down": "M106 P0 S0"}}
    assert validate_spec(spec) == []
    spec["machine"]["springback_table"] = "calibration/steel_1mm.csv"
    assert validate_spec(spec) == []


@pytest.mark.parametrize("garbage", [None, [], "spec", 3, True, [{}], {"rods": None},
                                     {"rods": [None], "poses": "x", "supports": [[]]},
                                     {"rods": [{"points": [[1, 2, 3]] * 3}], "joints": [1]}])
def test_garbage_gives_problems_not_exceptions(garbage: object) -> None:
    problems = validate_spec(garbage)
    assert problems and all(isinstance(p, str) and ": " in p for p in problems)


GARBAGE_VALUES = [None, True, "x", "", -1, 1e400, 10**400, math.nan, [], [None], {}, {"x": 1}]


def _all_paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    paths = [prefix] if prefix else []
    children = value.items() if isinstance(value, dict) else enumerate(value) \
        if isinstance(value, list) else []
    for key, child in children:
        paths += _all_paths(child, (*prefix, key))
    return paths


def test_any_value_replaced_anywhere_never_raises() -> None:
    base = minimal_spec()
    with_joint(base)
    with_servo(base)
    for path in _all_paths(base):
        for garbage in GARBAGE_VALUES:
            spec = copy.deepcopy(base)
            container = spec
            for key in path[:-1]:
                container = container[key]
            container[path[-1]] = garbage
            problems = validate_spec(spec)
            assert all(isinstance(p, str) and ": " in p for p in problems), (path, garbage)


def test_duplicate_json_key_is_reported(tmp_path: Path) -> None:
    text = MINIMAL.read_text().replace('"radius": 0.0005', '"radius": 0.0005, "radius": 0.001')
    result = run_validate(tmp_path, text)
    assert result.returncode == 2
    assert has_problem(result.stderr.splitlines(), "material.radius", "duplicate key")


@pytest.mark.parametrize(("old", "new", "path"), [
    ('"tensions": {"flexor": 1.0}', '"tensions": {"flexor": 1.0, "flexor": 2.0}', "poses[0].tensions.flexor"),
    ('"targets": {"tip": [0.09, 0, -0.03]}', '"targets": {"tip": [0.09, 0, -0.03], "tip": [0, 0, 0]}',
     "poses[0].targets.tip"),
])
def test_a_key_repeated_in_a_map_is_reported(old: str, new: str, path: str, tmp_path: Path) -> None:
    # Maps (targets, tensions, servos) were read without the repeated-key check objects have.
    text = MINIMAL.read_text()
    assert old in text
    result = run_validate(tmp_path, text.replace(old, new, 1))
    assert result.returncode == 2
    assert has_problem(result.stderr.splitlines(), path, "duplicate key"), result.stderr


def test_json_syntax_error_gives_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{\n  "bendit_spec": 1,\n  "material": }\n')
    with pytest.raises(SpecError) as caught:
        load_spec(path)
    assert caught.value.problems == ["(root): invalid JSON at line 3, column 15: Expecting value"]
    result = run_validate(tmp_path, path.read_text())
    assert result.returncode == 2
    assert "(root): invalid JSON at line 3, column 15" in result.stderr


def test_missing_file_is_a_spec_error(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="cannot read"):
        load_spec(tmp_path / "absent.json")


def test_spec_error_joins_problems_by_newlines() -> None:
    error = SpecError(["a: missing", "b: must be > 0"])
    assert error.problems == ["a: missing", "b: must be > 0"]
    assert str(error) == "a: missing\nb: must be > 0"


def test_normalize_fills_every_default() -> None:
    spec = minimal_spec()
    del spec["gravity"]
    del spec["cables"][0]["guides"][0]["offset"]
    spec["poses"][1]["tensions"] = {}
    normal = normalize_spec(spec)
    assert normal["machine"] == {"template_length": 0.020, "h_max": 0.040, "d_min": 0.007,
                                 "alpha_max_deg": 120.0}
    assert normal["gravity"] == [0.0, 0.0, 0.0]
    assert normal["options"] == {
        "max_iterations": 500, "tolerance": 1e-6, "cable_weight": 1e-6,
        "stages": ["material", "generic", "fabricable"], "sparsity_weight": 4e-3, "stage1_stiffness": "shared",
        "sparsity_alpha": 4.0, "stress_limit": 1.0, "algorithm": "by_stage", "template_pins": [],
        "user_templates": [],
        "label_threshold": 0.2, "stall_evaluations": 40, "template_choice": "similarity",
    }
    for key in ("joints", "loads", "masses"):
        assert normal[key] == []
    assert normal["servos"] == {}
    assert normal["rods"][0]["segment_length"] == pytest.approx(0.002)
    assert normal["rods"][0]["corner_angle_deg"] == 15.0
    assert normal["cables"][0]["guides"][0]["offset"] == [0.0, 0.0, 0.0]
    assert normal["poses"][1]["tensions"] == {"flexor": 0.0}
    assert normal["poses"][0]["loads"] == []
    assert validate_spec(normal) == []


def test_normalize_keeps_given_values_and_does_not_touch_its_input() -> None:
    spec = minimal_spec()
    spec["machine"] = {"d_min": 0.009}
    spec["rods"][0]["segment_length"] = 0.004
    spec["servos"] = {"flexor": {"channel": 1, "spool_radius": 0.01, "max_us": 2100}}
    before = copy.deepcopy(spec)
    normal = normalize_spec(spec)
    assert spec == before
    assert normal["machine"]["d_min"] == 0.009
    assert normal["machine"]["template_length"] == 0.020
    assert normal["rods"][0]["segment_length"] == 0.004
    assert normal["servos"]["flexor"] == {"channel": 1, "spool_radius": 0.01, "max_us": 2100,
                                          "neutral_us": 1500.0, "us_per_rad": 636.6,
                                          "min_us": 1000.0, "direction": 1}


def test_the_default_segment_of_a_thin_wire_counts_towards_the_edge_limit() -> None:
    spec = minimal_spec()
    spec["material"]["radius"] = 2e-6  # l = 80 um: 8 um edges, 12,500 over the 0.1 m finger
    spec.pop("machine", None)
    spec["rods"][0].pop("segment_length", None)
    assert validate_spec(spec) == []
    spec["rods"] = [{**spec["rods"][0], "name": f"r{k}"} for k in range(9)]
    spec["rods"][0]["name"] = "finger"
    problems = [p for p in validate_spec(spec) if "edges" in p]
    assert problems and problems[0].startswith("rods[0]: the default segment length"), problems


def test_short_rod_gets_thirty_segments() -> None:
    spec = minimal_spec()
    spec["rods"][0]["points"] = [[0, 0, 0], [0.03, 0, 0]]
    assert normalize_spec(spec)["rods"][0]["segment_length"] == pytest.approx(0.001)


def test_normalize_rejects_an_invalid_spec() -> None:
    spec = minimal_spec()
    spec["material"]["radius"] = -1
    with pytest.raises(SpecError) as caught:
        normalize_spec(spec)
    assert caught.value.problems == ["material.radius: must be > 0"]


def test_load_spec_returns_the_normalized_spec() -> None:
    assert load_spec(MINIMAL) == normalize_spec(minimal_spec())


@pytest.mark.parametrize(("radius", "row"), [
    (0.0005, (0.020, 0.040, 0.007)),
    (0.001, (0.032, 0.064, 0.011)),
    (0.002, (0.072, 0.144, 0.025)),
    (0.00075, (0.026, 0.052, 0.009)),  # halfway between the first two rows
    (0.0015, (0.052, 0.104, 0.018)),  # halfway between the last two rows
    (0.00025, (0.010, 0.020, 0.0035)),  # half the smallest radius: half its row
    (0.004, (0.144, 0.288, 0.050)),  # twice the largest radius: twice its row
])
def test_machine_defaults_follow_the_paper_table(radius: float, row: tuple[float, ...]) -> None:
    machine = machine_defaults(radius)
    lengths = (machine["template_length"], machine["h_max"], machine["d_min"])
    assert lengths == pytest.approx(row, rel=1e-12)
    assert machine["alpha_max_deg"] == 120.0


@pytest.mark.parametrize("radius", [0, -0.001, math.nan, math.inf, True])
def test_machine_defaults_reject_a_bad_radius(radius: float) -> None:
    with pytest.raises(ValueError):
        machine_defaults(radius)


def test_spec_layer_does_not_import_numpy() -> None:
    code = "import sys, bendit.spec, bendit.io_atomic; assert 'numpy' not in sys.modules"
    env = {**os.environ, "PYTHONPATH": str(ADDON)}
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=60)


def test_the_edge_limit_counts_the_edges_the_native_resampler_makes():
    # The count had been the length over the segment plus one per piece, unrounded: 13,000
    # right-angle corners 1.51 segments apart passed at 19,630 and built 26,000 edges.
    native = pytest.importorskip("bendit._native")
    from bendit.spec.validate import _resampled_edges

    rng = np.random.default_rng(1)
    for trial in range(200):
        n = int(rng.integers(3, 40))
        points = np.cumsum(rng.normal(size=(n, 3)) * rng.uniform(0.001, 0.02), axis=0)
        if trial % 3 == 0:  # straight runs and right angles too
            points[:, 2] = 0
            points[n // 2:, 1] = points[n // 2, 1]
        segment, corner = rng.uniform(0.0005, 0.02), float(rng.choice([0.0, 5.0, 15.0, 45.0]))
        made, _ = native.resample_polyline(points, segment, math.radians(corner))
        assert _resampled_edges([tuple(p) for p in points], segment, corner) == len(made) - 1, trial


def test_two_ends_a_junction_sends_the_same_way_are_refused_even_unnamed_as_a_pair():
    # A bridge run along a sibling's wire: the two were joined only through the hub, never to
    # each other, and the spec had passed; simulate found no equilibrium (branching-rigs audit).
    spec = {"bendit_spec": 1, "material": minimal_spec()["material"],
            "rods": [{"name": "spine", "points": [[0, 0, 0], [0, 0, 0.03]]},
                     {"name": "up", "points": [[0, 0, 0.03], [0, 0, 0.06]]},
                     {"name": "arm", "points": [[0, 0, 0.03], [0.0001, 0, 0.05], [0.03, 0, 0.06]]}],
            "joints": [{"a": {"rod": "spine", "end": "end"}, "b": {"rod": "up", "end": "start"}},
                       {"a": {"rod": "spine", "end": "end"}, "b": {"rod": "arm", "end": "start"}}],
            "supports": [{"rod": "spine", "s": 0.0, "type": "clamp"}], "poses": [{"name": "rest"}]}
    said = "the wire turns back on itself there, or two wires lie on each other"
    assert validate_spec(spec) == [f"joints[0]: rods 'up' and 'arm' leave the joint in the same direction "
                                   f"(within 1°: {said})"]
    spec["rods"][2]["points"][1] = [0.003, 0, 0.05]  # 8.5° apart: a narrow fork, allowed
    assert validate_spec(spec) == []
