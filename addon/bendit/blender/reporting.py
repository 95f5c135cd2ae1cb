"""What an operator shows instead of a traceback: the errors a user can act on, as reports."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..spec.errors import SpecError as CoreSpecError
from .core import CoreMissing
from .scene_to_spec import SpecError

# A scene or stored spec that cannot be used, a missing core, a failed solve, a file not written.
USER_ERRORS = (SpecError, CoreSpecError, CoreMissing, ValueError, KeyError, RuntimeError, OSError)


def guarded(op: Any, work: Callable[[], str]) -> set[str]:
    """Run ``work``: its message as INFO, or a user error as ERROR (the work changed nothing)."""
    try:
        message = work()
    except USER_ERRORS as exc:
        op.report({"ERROR"}, str(exc))
        return {"CANCELLED"}
    op.report({"INFO"}, message)
    return {"FINISHED"}


def redraw_3d(context: Any) -> None:
    """Redraw the 3D views, where the panels and the wires show what changed."""
    for area in context.screen.areas if context.screen else ():
        if area.type == "VIEW_3D":
            area.tag_redraw()
