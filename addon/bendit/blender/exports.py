"""Files for people and machines: the spec, bend programs and servo trajectories.

Bend programs and servo files go through the command line contract (docs/spec-v1.md) run
in-process, so the add-on needs nothing of the exporters but their documented interface.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
import tempfile
from typing import Any

from ..io_atomic import write_json_atomic
from ..servo.trajectory_csv import trajectory_rows
from . import selection, targets
from .scene_to_spec import scene_to_spec

FORMATS = ("lra", "ybc", "gcode", "svg", "diwire")


def save_spec(scene: Any, filepath: str) -> str:
    """Write the scene's design spec as JSON; return the path."""
    if not filepath or os.path.basename(filepath) in ("", ".", ".."):
        raise ValueError(f"Choose a file name for the spec (got {filepath!r})")
    spec = scene_to_spec(scene)
    os.makedirs(os.path.dirname(os.path.abspath(filepath)), exist_ok=True)  # as the other exports do
    write_json_atomic(filepath, spec, indent=1)  # an old spec survives a failed write
    return filepath


def stored_result(scene: Any) -> dict[str, Any]:
    scene = selection.scene_or_context(scene)
    if not scene.bendit.result_json:
        raise ValueError("No design result yet: run Design first")
    try:
        result = json.loads(scene.bendit.result_json)
    except json.JSONDecodeError:
        result = None
    if not isinstance(result, dict) or not isinstance(result.get("rods"), list):
        raise ValueError("The stored result is not a Bend-It result: run Design again")
    return result


def _run_cli(args: list[str], written_on: tuple[int, ...] = (0,)) -> None:
    """Run a command; RuntimeError with what it said unless its status is one of ``written_on``
    (output written). What it says still reaches the console (notes of a run that went well)."""
    from ..cli import main

    said = io.StringIO()
    try:
        with contextlib.redirect_stderr(said):
            status = main(args)
    except SystemExit as exc:  # argparse exits on bad arguments
        status = exc.code if isinstance(exc.code, int) else 2
    finally:
        sys.stderr.write(said.getvalue())
    if status not in written_on:
        message = said.getvalue().strip() or "see the console"
        raise RuntimeError(f"bendit {args[0]} failed with status {status}: {message}")


def export_bend_program(scene: Any, directory: str, format: str = "lra") -> list[str]:
    """Write the stored result's bend program, one file per rod; return the new files."""
    if format not in FORMATS:
        raise ValueError(f"Unknown format {format}; choose one of {', '.join(FORMATS)}")
    os.makedirs(directory, exist_ok=True)
    before = _stamps(directory)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "result.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(stored_result(scene), f)
        _run_cli(["export", path, "--format", format, "-o", directory])
    after = _stamps(directory)
    return sorted(os.path.join(directory, n) for n, t in after.items() if before.get(n) != t)


def _stamps(directory: str) -> dict[str, int]:
    """Modification time of each file, to tell which files an export (re)wrote."""
    return {e.name: e.stat().st_mtime_ns for e in os.scandir(directory) if e.is_file()}


def servo_frames(scene: Any) -> dict[str, Any]:
    """FRAMES.json content: every frame of the scene range where markers follow bones
    (:func:`_every_frame`), else the pose frames."""
    settings = scene.bendit
    rigs = {m.armature for m in settings.markers if m.armature is not None and m.bone}
    if rigs:
        per_frame = _every_frame(scene, rigs)
    else:
        per_frame = {pose.frame: targets.pose_targets(scene, pose) for pose in settings.poses}
    return {"fps": scene.render.fps / scene.render.fps_base,
            "frames": [{"frame": f, "targets": t} for f, t in sorted(per_frame.items())]}


def _every_frame(scene: Any, rigs: set[Any]) -> dict[int, dict[str, list[float]]]:
    """Each frame's targets: the markers that follow bones at their bone's tail there, the others
    (on curves, walking trajectories) where their poses put them (_along)."""
    frames = list(range(scene.frame_start, scene.frame_end + 1))
    per_frame: dict[int, dict[str, list[float]]] = {frame: {} for frame in frames}
    for rig in rigs:
        for frame, found in targets.sample_bone_markers(scene, rig, frames).items():
            per_frame[frame].update(found)
    for marker, track in _pose_tracks(scene).items():
        for frame in frames:
            per_frame[frame][marker] = _along(track, frame)
    return per_frame


Track = list[tuple[int, list[float]]]


def _pose_tracks(scene: Any) -> dict[str, Track]:
    """``(frame, target)`` by frame for each marker that follows no bone and has a target in some pose."""
    free = {m.name for m in scene.bendit.markers if m.armature is None or not m.bone}
    tracks: dict[str, Track] = {}
    for pose in scene.bendit.poses:
        for marker, target in targets.pose_targets(scene, pose).items():
            if marker in free:
                tracks.setdefault(marker, []).append((pose.frame, target))
    return {marker: sorted(track, key=lambda item: item[0]) for marker, track in tracks.items()}


def _along(track: Track, frame: int) -> list[float]:
    """A marker's target at ``frame``: linear between its poses' frames, held before the first
    and after the last (so its cable does not let go between poses)."""
    before = [item for item in track if item[0] <= frame]
    after = [item for item in track if item[0] >= frame]
    if not after:
        return before[-1][1]
    if not before:
        return after[0][1]
    (f0, p0), (f1, p1) = before[-1], after[0]
    t = (frame - f0) / (f1 - f0) if f1 != f0 else 0.0
    return [a + (b - a) * t for a, b in zip(p0, p1, strict=True)]


def export_servo(scene: Any, filepath: str) -> str:
    """Write the per-frame servo trajectory CSV for the stored result; return the path.

    Frames whose equilibrium did not converge are written all the same, flagged
    ``not_converged`` (the command's status 1, spec-v1): :func:`unconverged_frames` lists them.
    """
    with tempfile.TemporaryDirectory() as tmp:
        result_path, frames_path = os.path.join(tmp, "result.json"), os.path.join(tmp, "f.json")
        with open(result_path, "w", encoding="utf-8") as f:
            json.dump(stored_result(scene), f)
        with open(frames_path, "w", encoding="utf-8") as f:
            json.dump(servo_frames(scene), f)
        _run_cli(["servo", result_path, "--frames", frames_path, "-o", filepath], written_on=(0, 1))
    return filepath


def unconverged_frames(filepath: str) -> list[int]:
    """The frames of a servo trajectory CSV flagged ``not_converged``, sorted."""
    rows = trajectory_rows(filepath)
    return sorted({int(r["frame"]) for r in rows if "not_converged" in (r.get("flags") or "").split("|")})
