"""CI check of the headless workflow: scripts/batch_design.py on blend_examples/finger.blend.

The script runs as its own process (as a user would run it) with the installed package, and
every file it writes is read back and checked against the spec it saved.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, needs_core


def _rod_length(points: list[list[float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))


@pytest.fixture(scope="module")
def batch(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("batch_finger")
    args = [sys.executable, str(ROOT / "scripts" / "batch_design.py"), str(out),
            "--stages", "material"]
    run = subprocess.run(args, capture_output=True, text=True, timeout=600, cwd=ROOT)
    return out, run


@needs_core
def test_batch_script_succeeds(batch):
    _, run = batch
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "status " in run.stdout


@needs_core
def test_batch_spec_and_result_agree(batch):
    from bendit.spec import validate_spec

    out, _ = batch
    spec = json.loads((out / "spec.json").read_text())
    assert validate_spec(spec) == []
    assert [r["name"] for r in spec["rods"]] == ["finger.finger.0"]
    result = json.loads((out / "result.json").read_text())
    assert result["bendit_result"] == 1
    assert result["status"] in {"converged", "max_iterations"}
    assert [p["name"] for p in result["poses"]] == [p["name"] for p in spec["poses"]]
    assert all(p["converged"] for p in result["poses"])
    assert [s["name"] for s in result["stages"]] == ["input", "material"]
    (rod,) = result["rods"]
    assert rod["name"] == "finger.finger.0" and len(rod["rest_points"]) >= 2
    # The design never ends worse than the unmodified wire it started from.
    assert result["summary"]["error_max"] <= result["stages"][0]["error_max"] * (1 + 1e-9)


@needs_core
def test_batch_bend_program_cuts_the_designed_wire(batch):
    out, _ = batch
    (program,) = sorted((out / "bend").glob("*.csv"))
    assert program.name == "finger.finger.0.csv"
    rows = list(csv.DictReader(program.open()))
    assert rows and rows[-1]["kind"] == "end"
    result = json.loads((out / "result.json").read_text())
    cut = sum(float(r["feed_mm"]) for r in rows)
    assert cut == pytest.approx(_rod_length(result["rods"][0]["rest_points"]) * 1e3, abs=0.01)


@needs_core
def test_batch_designed_blend_has_the_wire(batch):
    import bpy

    out, _ = batch
    bpy.ops.wm.open_mainfile(filepath=str(out / "finger_designed.blend"))
    wire = bpy.data.objects["finger.finger.0.wire"]
    assert wire.bendit.result_of == "finger.finger.0"
    assert json.loads(bpy.context.scene.bendit.result_json)["status"] in {"converged",
                                                                         "max_iterations"}


@needs_core
def test_batch_servo_trajectory_covers_every_frame(batch):
    from bendit.servo.trajectory_csv import read_trajectory_csv

    out, _ = batch
    samples = read_trajectory_csv(out / "servo.csv")
    spec = json.loads((out / "spec.json").read_text())
    cables = {c["name"] for c in spec["cables"]}
    frames = sorted({s.frame for s in samples})
    assert {s.cable for s in samples} == cables
    assert len(samples) == len(frames) * len(cables)
    assert frames == list(range(frames[0], frames[-1] + 1))  # every frame of the scene range
    for s in samples:
        assert s.min_us <= s.pulse_us <= s.max_us
