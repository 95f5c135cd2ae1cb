"""A real Blender window under Xvfb draws the Bend-It sidebar tab (Debian's Blender 3.4+)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.skipif(not (shutil.which("blender") and shutil.which("Xvfb")),
                    reason="needs blender and Xvfb (scripts/install_blender_deps.sh)")
def test_sidebar_tab_is_drawn_in_a_real_window(tmp_path):
    shot = ROOT / "artifacts" / "blender_panel.png"
    shot.parent.mkdir(exist_ok=True)
    xvfb = subprocess.Popen(["Xvfb", ":91", "-screen", "0", "1280x800x24"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        run = subprocess.run(
            ["blender", "--factory-startup", "--python-exit-code", "1", "--python",
             str(ROOT / "tests/blender/window/show_panel.py"), "--", str(ROOT), str(shot)],
            env={"DISPLAY": ":91", "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
            capture_output=True, text=True, timeout=120)
    finally:
        xvfb.terminate()
        xvfb.wait()
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    report = json.loads(Path(f"{shot}.json").read_text())
    assert report["draw_count"] >= 1  # the sidebar really called BENDIT_PT_main.draw
    assert shot.stat().st_size > 10_000
    (ROOT / "docs" / "img").mkdir(parents=True, exist_ok=True)
    shutil.copy(shot, ROOT / "docs" / "img" / "blender_panel.png")
