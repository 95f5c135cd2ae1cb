"""``bendit.play_on_hardware`` (modal), ``bendit.stop_hardware``, ``bendit.refresh_ports`` and
the "Hardware" sub-panel.

Invoked from the panel, Play on Hardware starts a :func:`~.hardware_playback.play_on_hardware`
session, starts the timeline if it is not playing, and watches on a timer: Esc, the Stop
button or the timeline stopping ends it and closes the port; a device failure is reported in
the status bar (no traceback). Playback the operator started is cancelled with the frame
restored, so the scene is left as it was. Run without a window (``bpy.ops`` from a script,
``blender -b``; the bpy module runs ``INVOKE_DEFAULT`` this way too) it plays the
trajectory's frame range once in real time, without touching the scene's frame, and returns
when done.
"""

from __future__ import annotations

import time
from typing import Any

import bpy
from bpy.app.handlers import persistent

from . import hardware_props
from .hardware_playback import SESSIONS, HardwarePlayback, PlaybackError, play_on_hardware, stop_all
from .reporting import redraw_3d

RUNNING, STOPPED, FAILED = "RUNNING", "STOPPED", "FAILED"


def tick(session: HardwarePlayback, playing: bool) -> tuple[str, str]:
    """What the modal operator does on a timer event: (state, message)."""
    if session.error is not None:
        return FAILED, f"Play on hardware stopped: {session.error}"
    if session not in SESSIONS:
        return STOPPED, f"Stopped playing on {session.port_name}; port closed"
    if not playing:
        return STOPPED, f"Timeline stopped; {session.port_name} closed"
    frame = "—" if session.last_frame is None else str(session.last_frame)
    return RUNNING, (f"Bend-It: playing on {session.port_name} ({session.protocol}), "
                     f"frame {frame} — Esc to stop")


def _start(op: bpy.types.Operator, context: Any, send_current: bool) -> HardwarePlayback | None:
    settings = context.scene.bendit.hardware
    try:
        return play_on_hardware(
            context.scene, hardware_props.chosen_port(settings), settings.protocol,
            settings.trajectory_path or None, baud=settings.baud,
            multi_target=settings.multi_target, speed_us_s=settings.speed_us_s,
            acceleration=settings.acceleration, send_current=send_current)
    except PlaybackError as exc:
        op.report({"ERROR"}, str(exc))
        return None


def _report_notes(op: bpy.types.Operator, session: HardwarePlayback) -> None:
    for note in session.notes:
        op.report({"WARNING"}, note)


class BENDIT_OT_play_on_hardware(bpy.types.Operator):
    """Play the servo trajectory on the servo controller in step with the timeline (Esc stops)"""

    bl_idname = "bendit.play_on_hardware"
    bl_label = "Play on Hardware"

    _session: HardwarePlayback | None = None
    _timer: Any = None
    _started_playback = False

    def execute(self, context: Any) -> set[str]:
        if SESSIONS:
            self.report({"WARNING"}, "Already playing on hardware")
            return {"CANCELLED"}
        session = _start(self, context, send_current=False)
        if session is None:
            return {"CANCELLED"}
        _report_notes(self, session)
        first, last = session.table.frame_range
        start = time.monotonic()
        try:
            for frame in range(first, last + 1):
                wait = start + (frame - first) * session.duration_s - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
                session.step(frame)
            session.wait_sent()
            if session.error is not None:
                raise PlaybackError(session.error)
        except PlaybackError as exc:
            self.report({"ERROR"}, f"Play on hardware stopped: {exc}")
            return {"CANCELLED"}
        finally:
            session.stop()
        if session.device_errors is not None:
            self.report({"ERROR"}, f"Play on hardware: {session.device_errors}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Played frames {first}-{last} on {session.port_name}")
        return {"FINISHED"}

    def invoke(self, context: Any, _event: Any) -> set[str]:
        if context.window is None or context.screen is None:
            return self.execute(context)
        if SESSIONS:
            self.report({"WARNING"}, "Already playing on hardware")
            return {"CANCELLED"}
        self._session = _start(self, context, send_current=True)
        if self._session is None:
            return {"CANCELLED"}
        _report_notes(self, self._session)
        self._started_playback = not context.screen.is_animation_playing
        if self._started_playback:
            bpy.ops.screen.animation_play()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        context.workspace.status_text_set(tick(self._session, True)[1])
        redraw_3d(context)
        return {"RUNNING_MODAL"}

    def modal(self, context: Any, event: Any) -> set[str]:
        session = self._session
        assert session is not None
        if event.type == "ESC" and event.value == "PRESS":
            state, message = STOPPED, f"Stopped playing on {session.port_name}; port closed"
        elif event.type != "TIMER":
            return {"PASS_THROUGH"}
        else:
            state, message = tick(session, bool(context.screen and
                                                context.screen.is_animation_playing))
        if state == RUNNING:
            context.workspace.status_text_set(message)
            return {"PASS_THROUGH"}
        self._finish(context)
        if session.device_errors is not None:  # read as the port closed
            state, message = FAILED, f"Play on hardware: {session.device_errors}"
        self.report({"ERROR"} if state == FAILED else {"INFO"}, message)
        return {"CANCELLED"} if state == FAILED or event.type == "ESC" else {"FINISHED"}

    def _finish(self, context: Any) -> None:
        if self._session is not None:
            self._session.stop()
        if self._started_playback and context.screen and context.screen.is_animation_playing:
            bpy.ops.screen.animation_cancel(restore_frame=True)
        context.window_manager.event_timer_remove(self._timer)
        context.workspace.status_text_set(None)
        redraw_3d(context)


class BENDIT_OT_stop_hardware(bpy.types.Operator):
    """Stop playing on the servo controller and close the port"""

    bl_idname = "bendit.stop_hardware"
    bl_label = "Stop Hardware"

    def execute(self, _context: Any) -> set[str]:
        sessions = list(SESSIONS)
        stop_all()
        for session in sessions:
            if session.device_errors is not None:
                self.report({"ERROR"}, f"Play on hardware: {session.device_errors}")
        ports = ", ".join(s.port_name for s in sessions)
        self.report({"INFO"}, f"Closed {ports}" if ports else "Nothing was playing")
        return {"FINISHED"}


class BENDIT_OT_refresh_ports(bpy.types.Operator):
    """List the serial ports again"""

    bl_idname = "bendit.refresh_ports"
    bl_label = "Refresh Ports"

    def execute(self, context: Any) -> set[str]:
        found = hardware_props.refresh_ports()
        self.report({"INFO"}, f"{len(found)} serial port(s)" + (": " + ", ".join(found)
                                                                 if found else ""))
        redraw_3d(context)
        return {"FINISHED"}


class BENDIT_PT_hardware(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Bend-It"
    bl_label = "Hardware"
    bl_parent_id = "BENDIT_PT_main"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context: Any) -> None:
        layout, settings = self.layout, context.scene.bendit.hardware
        row = layout.row(align=True)
        row.prop(settings, "port")
        row.operator("bendit.refresh_ports", text="", icon="FILE_REFRESH")
        layout.prop(settings, "custom_port")
        layout.row().prop(settings, "protocol", expand=True)
        layout.prop(settings, "trajectory_path")
        col = layout.column(align=True)
        col.prop(settings, "baud")
        if settings.protocol == "maestro":
            col.prop(settings, "multi_target")
            col.prop(settings, "speed_us_s")
            col.prop(settings, "acceleration")
        if SESSIONS:
            session = SESSIONS[0]
            layout.label(text=f"Playing on {session.port_name} — Esc stops", icon="PLAY")
            layout.operator("bendit.stop_hardware", icon="PAUSE")
        else:
            layout.operator("bendit.play_on_hardware", icon="PLAY")


OPERATORS = (BENDIT_OT_play_on_hardware, BENDIT_OT_stop_hardware, BENDIT_OT_refresh_ports)


@persistent
def _stop_on_load(*_args: Any) -> None:
    """A file load ends every session (its ports are closed)."""
    stop_all()


def register() -> None:
    for cls in OPERATORS:
        bpy.utils.register_class(cls)
    if _stop_on_load not in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.append(_stop_on_load)


def unregister() -> None:
    stop_all()
    while _stop_on_load in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(_stop_on_load)
    for cls in reversed(OPERATORS):
        bpy.utils.unregister_class(cls)
