"""The extension zip installs and enables in Blender, and its add-on works from the name Blender
gives it (``bl_ext.user_default.bendit``) with no top-level ``bendit`` on the path, as in a real
Blender's Python: an absolute ``import bendit`` had made register() fail there."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import bendit
import pytest
from conftest import needs_core

ROOT = Path(__file__).resolve().parents[2]
INSTALL = textwrap.dedent('''
    import importlib, importlib.abc, json, sys

    class NoTopLevelBendit(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == "bendit" or name.startswith("bendit."):
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)

    sys.meta_path.insert(0, NoTopLevelBendit())
    import bpy

    assert bpy.ops.extensions.package_install_files(filepath=sys.argv[1], repo="user_default",
                                                    enable_on_install=True) == {"FINISHED"}
    assert "bl_ext.user_default.bendit" in bpy.context.preferences.addons.keys()
    addon = sys.modules["bl_ext.user_default.bendit"]
    pipeline = importlib.import_module("bl_ext.user_default.bendit.pipeline")
    scene = bpy.context.scene
    scene.bendit.result_json = json.dumps(pipeline.simulate_spec(json.load(open(sys.argv[2]))))
    print("OK", len(addon.blender.export_bend_program(scene, sys.argv[3], "lra")))
''')


def _blender_ext() -> Path | None:
    """Blender's own extension tool, shipped inside the bpy wheel."""
    import bpy

    tool = Path(bpy.utils.system_resource("SCRIPTS")) / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    return tool if tool.exists() else None


@needs_core
def test_the_packaged_extension_installs_enables_and_exports(tmp_path):
    tool = _blender_ext()
    if tool is None:
        pytest.skip("no blender_ext.py in this bpy")
    source = tmp_path / "src" / "bendit"  # the tested package (its native module inside) as the zip's source
    shutil.copytree(Path(bendit.__file__).parent, source, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "addon" / "bendit" / "blender_manifest.toml", source)
    zip_path = tmp_path / "bendit.zip"
    for step in (["build", "--source-dir", str(source), "--output-filepath", str(zip_path)],
                 ["validate", str(zip_path)]):
        run = subprocess.run([sys.executable, str(tool), *step], capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    (tmp_path / "out").mkdir()
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(tmp_path / "user")}  # a throwaway user folder
    spec = ROOT / "tests" / "data" / "minimal_finger.json"
    run = subprocess.run([sys.executable, "-c", INSTALL, str(zip_path), str(spec), str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=300, env=env)
    assert run.returncode == 0 and run.stdout.strip().endswith("OK 1"), run.stdout[-2000:] + run.stderr[-3000:]
    assert (tmp_path / "out" / "finger.csv").read_text().startswith("length_mm,")
