"""Run inside a real Blender window: build the finger, open the Bend-It tab, screenshot it.

``blender --factory-startup --python-exit-code 1 --python show_panel.py -- ROOT PKGS REPORT OUT``
PKGS holds the bendit package under test. Writes OUT (PNG) and REPORT (JSON: how often the
panel's draw ran, which bendit was imported).
"""

import json
import sys

import bpy

root, pkgs, report, out = sys.argv[sys.argv.index("--") + 1:][:4]
sys.path[:0] = [pkgs, f"{root}/scripts"]

import bendit  # noqa: E402

bpy.context.preferences.view.show_splash = False  # it would cover the sidebar
bendit.register()  # the legacy add-on path: Blender 3.4 has no extensions


def _show() -> None:
    try:
        _build()
    except Exception:  # a failure must end Blender, not leave the window up
        import traceback

        traceback.print_exc()
        sys.exit(1)


def _build() -> None:
    import example_scenes

    example_scenes.finger(fresh=False)
    window = bpy.context.window_manager.windows[0]
    area = max((a for a in window.screen.areas), key=lambda a: a.width * a.height)
    area.type = "VIEW_3D"
    space = area.spaces.active
    space.show_region_ui = True
    region = next(r for r in area.regions if r.type == "UI")
    if hasattr(region, "active_panel_category"):  # 4.1+
        region.active_panel_category = "Bend-It"
    else:  # 3.4 cannot switch tabs from Python: show the panels in the default tab
        from bendit.blender import panels

        for cls in panels.CLASSES:
            bpy.utils.unregister_class(cls)
            cls.bl_category = "Item"
            bpy.utils.register_class(cls)
    bpy.app.timers.register(_shoot, first_interval=2.0)


def _shoot() -> None:
    from bendit.blender import panels

    window = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=window):
        bpy.ops.screen.screenshot(filepath=out)
    with open(report, "w") as f:
        json.dump({"draw_count": panels.DRAW_COUNT[0], "version": bpy.app.version_string,
                   "bendit": bendit.__file__}, f)
    bpy.ops.wm.quit_blender()


bpy.app.timers.register(_show, first_interval=1.0)
