"""What the window scripts share: the 3D view's context, Esc as a real window event, and a
timer step that ends Blender with the error instead of leaving the window up."""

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
