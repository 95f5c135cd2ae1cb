"""``servo`` against spec-v1's exit statuses: every problem of the result or FRAMES.json is a
line naming its JSON path and exit 2 with nothing written; ``servos`` is optional."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import pytest
from bendit.cli import main
from emulators.frame_solutions import Solution

SPEC_PATH = Path(__file__).parent / "data" / "minimal_finger.json"
SPEC = json.loads(SPEC_PATH.read_text())
SERVO = {"channel": 1, "spool_radius": 0.008}
FRAMES = {"fps": 24, "frames": [{"frame": 1, "targets": {"tip": [0.09, 0, -0.03]}},
                                {"frame": 2, "targets": {"tip": [0.08, 0, -0.045]}}]}


@pytest.fixture
def fits(monkeypatch):
    """A stand-in solver; records the keyword arguments of every call."""
    calls: list[dict] = []

    def fit_frames(result, frames, **kwargs):
        calls.append(kwargs)
        return [Solution(f["frame"], {"flexor": 1.0}, {"flexor": 0.1}) for f in frames]

    monkeypatch.setitem(sys.modules, "bendit.tracking", types.SimpleNamespace(fit_frames=fit_frames))
    return calls


def _args(tmp_path, servos=None, frames_text=None, result=None):
    """servo's arguments for a result embedding the minimal finger (with ``servos`` if given)
    and a frames file (FRAMES unless its text is given)."""
    spec = SPEC if servos is None else {**SPEC, "servos": servos}
    document = {"bendit_result": 1, "spec": spec} if result is None else result
    (tmp_path / "r.json").write_text(json.dumps(document))
    (tmp_path / "f.json").write_text(frames_text or json.dumps(FRAMES))
    return ["servo", str(tmp_path / "r.json"), "--frames", str(tmp_path / "f.json"),
            "-o", str(tmp_path / "t.csv"), "--quiet"]


def _refused(tmp_path, capsys, args) -> list[str]:
    assert main(args) == 2
    assert not (tmp_path / "t.csv").exists()
    return capsys.readouterr().err.splitlines()


@pytest.mark.parametrize("fps", ["1e-320", "1e308", "0.0005", "20000"])
def test_fps_must_be_a_frame_rate_whose_times_can_be_written(tmp_path, capsys, fits, fps):
    text = json.dumps(FRAMES).replace('"fps": 24', f'"fps": {fps}')
    lines = _refused(tmp_path, capsys, _args(tmp_path, {"flexor": SERVO}, text))
    assert lines == [f"fps: must be from 0.001 to 10000 frames a second, got {json.loads(fps)}"]
    assert not fits


@pytest.mark.parametrize("fps", ["NaN", "Infinity", "-Infinity", "0", "-24", "true", '"24"', "null",
                                 pytest.param("1" + "0" * 400, id="beyond-float")])
def test_fps_must_be_a_finite_number_above_zero(tmp_path, capsys, fits, fps):
    text = json.dumps(FRAMES).replace('"fps": 24', f'"fps": {fps}')
    lines = _refused(tmp_path, capsys, _args(tmp_path, {"flexor": SERVO}, text))
    assert lines == [f"fps: must be a finite number > 0, got {fps}"]
    assert not fits


def test_every_problem_of_the_frames_file_is_reported_at_once(tmp_path, capsys, fits):
    frames = {"fps": float("nan"), "frames": [
        {"frame": 1.0, "targets": {"tip": [0.09, 0, float("nan")]}},
        {"frame": 2, "targets": {"tip": [0.08, 0]}}]}
    lines = _refused(tmp_path, capsys, _args(tmp_path, {"flexor": SERVO}, json.dumps(frames)))
    assert lines == ["fps: must be a finite number > 0, got NaN", "frames[0].frame: must be an integer",
                     "frames[0].targets.tip: must be [x, y, z], three finite numbers (m)",
                     "frames[1].targets.tip: must be [x, y, z], three finite numbers (m)"]


def test_repeated_keys_in_the_frames_file_are_errors(tmp_path, capsys, fits):
    text = ('{"fps": 24, "fps": 0.001, "frames": [{"frame": 1, "frame": 2, '
            '"targets": {"tip": [0.09, 0, -0.03], "tip": [0.08, 0, -0.045]}}]}')
    lines = _refused(tmp_path, capsys, _args(tmp_path, {"flexor": SERVO}, text))
    assert lines == ["fps: duplicate key (JSON keeps only the last value)",
                     "frames[0].frame: duplicate key (JSON keeps only the last value)",
                     "frames[0].targets.tip: duplicate key (JSON keeps only the last value)"]


@pytest.mark.parametrize("servos, path", [
    ({"flexor": {**SERVO, "min_us": 2000, "max_us": 1000}}, "servos.flexor.max_us"),
    ({"flexor": {**SERVO, "neutral_us": 3000}}, "servos.flexor.neutral_us"),
    ({"flexor": SERVO, "ghost": {"channel": 2, "spool_radius": 0.008}}, "servos.ghost"),
    ({"flexor": {**SERVO, "min_us": "abc"}}, "servos.flexor.min_us"),
    ({"flexor": {**SERVO, "max_us": None}}, "servos.flexor.max_us"),
    ({"flexor": {**SERVO, "us_per_rad": 0}}, "servos.flexor.us_per_rad"),
    ({"flexor": {**SERVO, "max_speed_rad_s": True}}, "servos.flexor.max_speed_rad_s"),
    ({"flexor": {**SERVO, "channel": 1.5}}, "servos.flexor.channel"),
    ({"flexor": {**SERVO, "direction": 2}}, "servos.flexor.direction"),
    ({"flexor": {"channel": 0}}, "servos.flexor.spool_radius"),
    ({"flexor": 3}, "servos.flexor"),
    (["flexor"], "servos"),
])
def test_a_servo_problem_names_its_field_under_servos(tmp_path, capsys, fits, servos, path):
    lines = _refused(tmp_path, capsys, _args(tmp_path, servos))
    assert len(lines) == 1 and lines[0].startswith(f"{path}: "), lines


def test_a_servo_problem_does_not_hide_the_frames_files(tmp_path, capsys, fits):
    # The frames were checked only against a spec that normalised: the unknown marker went unsaid.
    frames = {"fps": 24, "frames": [{"frame": 1, "targets": {"thumb": [0.09, 0, -0.03]}}]}
    servos = {"flexor": {**SERVO, "min_us": 1500, "max_us": 1000}}
    lines = _refused(tmp_path, capsys, _args(tmp_path, servos, frames_text=json.dumps(frames)))
    assert [line.split(": ")[0] for line in lines] == ["servos.flexor.max_us", "frames[0].targets.thumb"], lines


def test_other_problems_of_the_embedded_spec_are_under_spec(tmp_path, capsys, fits):
    spec = {**SPEC, "material": {**SPEC["material"], "radius": -1}}
    lines = _refused(tmp_path, capsys, _args(tmp_path, result={"bendit_result": 1, "spec": spec}))
    assert lines == ["spec.material.radius: must be > 0"]


@pytest.mark.parametrize("document, message", [
    (SPEC, "not a result of simulate or design (no bendit_result field); it is a design spec"),
    ([1, 2], "not a result of simulate or design"),
    ({"bendit_result": 2, "spec": SPEC}, "bendit_result: must be 1, got 2"),
    ({"bendit_result": 1}, "spec: missing"),
    ({"bendit_result": 1, "spec": [SPEC]}, "spec: must be an object"),
])
def test_a_file_that_is_not_a_result_says_so(tmp_path, capsys, fits, document, message):
    lines = _refused(tmp_path, capsys, _args(tmp_path, result=document))
    assert len(lines) == 1 and message in lines[0], lines


def test_threads_goes_to_the_frame_solves(tmp_path, fits):
    assert main([*_args(tmp_path, {"flexor": SERVO}), "--threads", "3"]) == 0
    assert fits[-1]["threads"] == 3
    with pytest.raises(SystemExit) as caught:
        main([*_args(tmp_path, {"flexor": SERVO}), "--threads", "0"])
    assert caught.value.code == 2


def test_a_result_without_servos_gives_lengths_and_empty_pulses(tmp_path, capsys):
    result = tmp_path / "sim.json"
    assert main(["simulate", str(SPEC_PATH), "-o", str(result), "--quiet"]) == 0
    (tmp_path / "f.json").write_text(json.dumps(FRAMES))
    out = tmp_path / "t.csv"
    code = main(["servo", str(result), "--frames", str(tmp_path / "f.json"), "-o", str(out)])
    assert code in (0, 1)  # 1: a frame did not converge; the file is written either way
    err = capsys.readouterr().err
    assert "note: cable 'flexor' has no servo in spec.servos: pulse_us left empty" in err
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    assert [(r[0], r[2]) for r in rows] == [("1", "flexor"), ("2", "flexor")]
    assert all(float(r[3]) > 0 and 0.05 < float(r[4]) < 0.2 and r[5:9] == [""] * 4 for r in rows)


@pytest.mark.parametrize(("stage", "noted"), [("material", True), ("fabricable", False), ("input", False)])
def test_a_design_that_ended_at_stage1_is_noted(tmp_path, capsys, fits, stage, noted):
    # Stage 1's softening lives in its poses, not in result.spec: the frames are for a stiffer wire.
    result = {"bendit_result": 1, "spec": {**SPEC, "servos": {"flexor": SERVO}}, "summary": {"stage": stage}}
    args = [a for a in _args(tmp_path, result=result) if a != "--quiet"]
    assert main(args) == 0
    assert ("ended at Stage 1 (material)" in capsys.readouterr().err) == noted


def test_a_target_coordinate_beyond_float_range_is_named(tmp_path, capsys, fits):
    # A 401-digit integer had raised OverflowError from math.isfinite (a traceback, exit 1).
    text = json.dumps(FRAMES).replace("0.09", "1" + "0" * 400, 1)
    assert "1" + "0" * 400 in text
    lines = _refused(tmp_path, capsys, _args(tmp_path, {"flexor": SERVO}, text))
    assert any("targets.tip: must be [x, y, z], three finite numbers (m)" in line for line in lines), lines


def test_how_far_the_frames_miss_and_which_pulses_were_held_are_said(tmp_path, capsys, monkeypatch):
    # Frames 5 m off their targets had gone out with exit 0 and no word; a servo held at its
    # limit in 9 of 12 frames was a "(flags: clamped_max)" at the end, and nothing with --quiet.
    def fit_frames(result, frames, **kwargs):
        return [Solution(f["frame"], {"flexor": 1.0}, {"flexor": 0.1 - 0.01 * i}, error_max=0.001 * (i + 1),
                         errors={"tip": 0.001 * (i + 1)}) for i, f in enumerate(frames)]

    monkeypatch.setitem(sys.modules, "bendit.tracking", types.SimpleNamespace(fit_frames=fit_frames))
    servo = {**SERVO, "min_us": 1000}  # the second frame's cable 10 mm shorter: 1500 - 795 us
    args = _args(tmp_path, {"flexor": servo})
    assert main(args) == 0
    assert capsys.readouterr().err.splitlines() == [
        "warning: cable flexor: 1 of 2 frames ask a pulse too low and are held at min_us 1000 (frame 2): "
        "the servo cannot follow the cable there"]
    assert main([a for a in args if a != "--quiet"]) == 0
    assert capsys.readouterr().err.splitlines()[-1] == (
        "targets missed by 2.00 mm at most (frame 2, marker tip), 1.50 mm on average")


def test_a_design_budget_of_a_few_iterations_still_fits_the_slack_frame(tmp_path):
    """A frame's fit gets at least FRAME_ITERATIONS evaluations: with the spec's
    options.max_iterations of 10 (a quick design's budget a stage) the finger's rest frame, whose
    tension creeps to 0, had been flagged not_converged and servo had exited 1."""
    spec = json.loads(Path(__file__).with_name("data").joinpath("finger.json").read_text())
    spec["options"]["max_iterations"] = 10
    # Its curls start the frame (the nearest targets); a pose without targets gives the rest shape.
    spec["poses"].append({"name": "slack", "tensions": {"flexor": 0.0}})
    (tmp_path / "s.json").write_text(json.dumps(spec))
    result = tmp_path / "r.json"
    assert main(["simulate", str(tmp_path / "s.json"), "-o", str(result), "--quiet"]) == 0
    rest = json.loads(result.read_text())["poses"][-1]["markers"]
    (tmp_path / "f.json").write_text(json.dumps({"fps": 24, "frames": [{"frame": 1, "targets": rest}]}))
    out = tmp_path / "t.csv"
    assert main(["servo", str(result), "--frames", str(tmp_path / "f.json"), "-o", str(out), "--quiet"]) == 0
    row = out.read_text().splitlines()[1].split(",")
    assert float(row[3]) < 1e-6 and "not_converged" not in row[-1]
