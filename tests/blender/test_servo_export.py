"""Export Servo Trajectory writes frames that did not converge, flagged, as the CLI does."""

from __future__ import annotations

import bpy
import example_scenes as ex
from bendit import blender as bb
from conftest import needs_core


@needs_core
def test_frames_that_do_not_converge_are_written_flagged_not_refused(scene, tmp_path, monkeypatch):
    scene.unit_settings.scale_length = 0.001  # a rig drawn in millimetres
    rig = ex.chain_rig(scene, "arm", [(0, 0, 0), (40, 0, 0), (70, 0, 0), (95, 0, 0)])
    (rod,) = bb.wire_from_bones([rig], scene=scene)
    for k, frame in enumerate((1, 12, 24)):  # a sideways swing a cable below the wire cannot make
        for pb in rig.pose.bones:
            pb.rotation_mode = "XYZ"
            pb.rotation_euler = (0, 0, 0.6 * k)
            pb.keyframe_insert("rotation_euler", frame=frame)
    scene.frame_start, scene.frame_end = 1, 24
    bb.add_cable(scene, rod, 1.0, guides=[(rod, 0.5, (0, 0, -4))], anchor_location=(-10, 0, -5),
                 anchor_size=5, name="flex", offset=(0, 0, -4))
    bb.targets_from_keyframes(rig, scene=scene)
    scene.bendit.max_iterations = 5
    bb.apply_result(scene, bb.design(scene))
    # A frame's fit gets at least FRAME_ITERATIONS whatever the design's budget: one, so some end short.
    from bendit.core import frame_tracking

    monkeypatch.setattr(frame_tracking, "FRAME_ITERATIONS", 1)
    path = str(tmp_path / "servo.csv")
    assert bb.export_servo(scene, path) == path
    rows = open(path, encoding="utf-8").read().splitlines()
    assert len(rows) == 1 + 24  # a header and every frame of the range
    missed = bb.unconverged_frames(path)
    assert missed and set(missed) <= set(range(1, 25))
    assert sum("not_converged" in row for row in rows) == len(missed)
    assert bpy.ops.bendit.export_servo(filepath=path) == {"FINISHED"}
