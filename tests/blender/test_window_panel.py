"""A real Blender window under Xvfb (Debian's Blender 3.4+): the sidebar tab, the modal design.

The window runs the *installed* bendit package (the one pip put in site-packages), linked
alone into a temporary directory so Blender's own Python keeps its own NumPy.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import bendit
import pytest

ROOT = Path(__file__).resolve().parents[2]
WINDOW = Path(__file__).resolve().parent / "window"

needs_window = pytest.mark.skipif(
    not (shutil.which("blender") and shutil.which("Xvfb")),
    reason="needs Debian's blender and Xvfb on PATH (scripts/install_blender_deps.sh)")


def installed_package_dir(tmp_path: Path) -> Path:
    """A directory holding only a link to the imported bendit package."""
    where = tmp_path / "pkgs"
    where.mkdir()
    (where / "bendit").symlink_to(Path(bendit.__file__).resolve().parent, True)
    return where


def run_in_window(script: str, tmp_path: Path, *args: str, timeout: float = 180,
                  blender_args: tuple[str, ...] = ()) -> dict:
    """Run ``window/<script>`` in Blender on a fresh Xvfb display; return its JSON report.

    A crash fails the test: the scripts invoke operators by shortcut (harness.py), not under
    ``temp_override``, which made Debian's Blender 3.4 crash in 4 of 10 runs of the hardware
    script (and in all 3 tries of one CI run).
    """
    run, report = _window_run(script, tmp_path, args, timeout, blender_args)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    data = json.loads(report.read_text())
    # The window ran the installed package, not the source tree.
    assert Path(data["bendit"]).resolve().parent == Path(bendit.__file__).resolve().parent
    return data


def _window_run(script: str, tmp_path: Path, args: tuple[str, ...], timeout: float,
                blender_args: tuple[str, ...]) -> tuple[subprocess.CompletedProcess, Path]:
    report = tmp_path / "report.json"
    read, write = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1280x800x24",
                             "-nolisten", "tcp"], pass_fds=(write,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    try:
        with os.fdopen(read) as pipe:
            display = pipe.readline().strip()
        assert display, "Xvfb did not start"
        run = subprocess.run(
            ["blender", "--factory-startup", *blender_args, "--python-exit-code", "1", "--python",
             str(WINDOW / script), "--", str(ROOT), str(installed_package_dir(tmp_path)),
             str(report), *args],
            env={"DISPLAY": f":{display}", "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
            capture_output=True, text=True, timeout=timeout)
    finally:
        xvfb.terminate()
        xvfb.wait()
    return run, report


@needs_window
def test_sidebar_tab_is_drawn_in_a_real_window(tmp_path):
    shot = ROOT / "artifacts" / "blender_panel.png"
    shot.parent.mkdir(exist_ok=True)
    report = run_in_window("show_panel.py", tmp_path, str(shot))
    assert report["draw_count"] >= 1  # the sidebar really called BENDIT_PT_main.draw
    assert shot.stat().st_size > 10_000
    if os.environ.get("BENDIT_UPDATE_SCREENSHOT"):  # refresh the one docs/blender.md shows
        shutil.copy(shot, ROOT / "docs" / "img" / "blender_panel.png")


@needs_window
def test_modal_design_runs_on_window_events_and_esc_cancels(tmp_path):
    report = run_in_window("modal_design.py", tmp_path, blender_args=("--enable-event-simulate",))
    assert "error" not in report, report.get("error")
    assert report["running"]  # Design's shortcut started a modal design
    # Timer events reached the modal handler, which drained the worker's progress.
    assert report["polled_iteration"] > 0
    assert not report["worker_touched_main"]  # the core ran on the worker thread
    # Esc, delivered by the window's event loop: the worker saw the cancel, the job ended and
    # the scene is exactly as before.
    assert report["cancel_seen"] and report["active_after_cancel"] == 0
    assert report["after_cancel"] == report["before"]
    # A second run finishes through timer events and writes its results back.
    assert report["active_after_finish"] == 0
    assert "finger.finger.0.wire" in report["results"]


@needs_window
def test_file_load_stops_a_modal_design_and_use_alternative_refines_modally(tmp_path):
    report = run_in_window("load_and_refine.py", tmp_path, blender_args=("--enable-event-simulate",))
    assert "error" not in report, report.get("error")
    # Opening a file mid-design stops the job, forgets it and applies nothing to the new file;
    # Design runs again there.
    assert report["active_before_load"] == 1
    assert report["active_after_load"] == 0 and not report["worker_alive"]
    assert report["objects_after_load"] == []
    assert report["designed_after_load"]
    # Use Alternative after a full design refines on the worker with progress; the scene is
    # untouched while it runs and after Esc; a finished run swaps the template in and pins it.
    assert report["refine_label"] == "Refinement"
    assert report["refine_iteration"] > 0
    assert report["while_refining"] == report["before_refine"]
    assert report["active_after_esc"] == 0 and report["after_esc"] == report["before_refine"]
    assert report["active_after_refine"] == 0
    assert report["after_refine"][2] == [["T7", ["T3"]]]  # (type, alternatives), as JSON
    assert report["after_refine"][3] == [["finger.finger.0", 0, "T7"]]
