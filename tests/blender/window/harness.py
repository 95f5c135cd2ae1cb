"""What the window scripts share: the 3D view's context, Esc and an operator's shortcut as real
window events, and a timer step that ends Blender with the error instead of leaving the window
up."""

import traceback
from collections.abc import Callable

import bpy


def window_context():
    """The first window and a temp_override context for its 3D view."""
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    return window, {"window": window, "screen": window.screen, "area": area, "region": region}


def press_esc() -> None:
    window, _ = window_context()
    window.event_simulate(type="ESC", value="PRESS")
    window.event_simulate(type="ESC", value="RELEASE")


# A key no default keymap uses, bound to an operator by invoke_by_shortcut.
SHORTCUT = "F19"


def invoke_by_shortcut(idname: str, **properties) -> None:
    """Invoke operator ``idname`` (with ``properties``) as a user's shortcut does: a temporary
    add-on keymap item and a simulated key press over the 3D view, handled by the next event
    loop.

    Not ``bpy.ops`` under ``temp_override`` when other Python threads live (a streaming
    worker, a design job, a device emulator): Blender 3.4 then reads the override's context
    members without taking the GIL whenever another thread holds it (its check asks whether
    *any* thread holds the GIL), and crashes in PyDict_GetItemString.
    """
    window, context = window_context()
    keymap = bpy.context.window_manager.keyconfigs.addon.keymaps.new("3D View",
                                                                     space_type="VIEW_3D")
    for item in [i for i in keymap.keymap_items if i.type == SHORTCUT]:
        keymap.keymap_items.remove(item)
    item = keymap.keymap_items.new(idname, SHORTCUT, "PRESS")
    for name, value in properties.items():
        setattr(item.properties, name, value)
    region = context["region"]
    x, y = region.x + region.width // 2, region.y + region.height // 2
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type=SHORTCUT, value="PRESS", x=x, y=y)
    window.event_simulate(type=SHORTCUT, value="RELEASE", x=x, y=y)


def guarded(step: Callable, report: dict, finish: Callable[[], None]) -> Callable:
    """``step`` as a timer callback: an exception goes into ``report["error"]``, then ``finish``."""
    def wrapped():
        try:
            return step()
        except Exception:
            traceback.print_exc()
            report["error"] = traceback.format_exc()
            finish()
            return None
    return wrapped
