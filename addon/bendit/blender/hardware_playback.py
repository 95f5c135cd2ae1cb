"""Play the servo trajectory on a Maestro or SSC-32 in step with Blender's timeline.

:func:`play_on_hardware` opens the port, loads the trajectory and returns a
:class:`HardwarePlayback` session. While the session is active a ``frame_change_post``
handler sends, on every frame change of its scene, that frame's pulses (see
:class:`~.hardware_stream.FrameTable`: clamped to each servo's limits, blended between
trajectory frames, nothing outside the trajectory): one SSC-32 group move timed by the frame
duration (``T`` = 1000 / fps ms), or Maestro set-target commands (one ``0x84`` per channel,
or one ``0x9F`` with ``multi_target``). The serial writes run on a worker thread fed by a
queue (:class:`~.hardware_stream.FrameStreamer`); only the main thread touches bpy, and the
session never writes to the scene. A Maestro's error register is read (Get Errors, which
clears it) before the first frame, every second while frames go out (an error ends the
playback as a failed write does, with its names in ``error``) and when the session stops, as
``bendit stream`` does: errors from before are in ``notes``, errors at the end in
``device_errors`` (each sent the servos home, so the motion was not what was played).

A failed write (the device vanished) ends the worker and sets ``error``; the next frame
change (or the operator's timer) stops the session and closes the port, and
:meth:`HardwarePlayback.step` raises :class:`PlaybackError` with the message. The
``bendit.play_on_hardware`` operator (hardware_ops.py) ties a session to the timeline's
playback and reports in the status bar.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import bpy

from ..servo.trajectory_csv import TrajectoryCsvError, read_trajectory_csv
from . import exports
from .hardware_stream import (
    NO_PYSERIAL,
    PROTOCOLS,
    FrameStreamer,
    FrameTable,
    PlaybackError,
    check_encodable,
    hardware,
)

if TYPE_CHECKING:
    import serial

    from ..servo.mapping import ServoSample

__all__ = ["SESSIONS", "HardwarePlayback", "PlaybackError", "load_trajectory",
           "play_on_hardware", "stop_all"]

# Active sessions, read by the frame handler, the panel and the operator.
SESSIONS: list[HardwarePlayback] = []


def scene_fps(scene: Any) -> float:
    return scene.render.fps / scene.render.fps_base


def load_trajectory(scene: Any, trajectory: str | os.PathLike | Sequence[ServoSample] | None
                    ) -> list[ServoSample]:
    """Servo rows: ``None`` runs the scene's stored design result through the same path as
    :func:`~.exports.export_servo` (so does an empty path: the panel's field left blank); a
    path reads that CSV; rows are taken as they are."""
    if trajectory is None or (isinstance(trajectory, str) and not trajectory.strip()):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "servo.csv")
            try:
                exports.export_servo(scene, path)
                return read_trajectory_csv(path)
            except (ValueError, RuntimeError, OSError) as exc:
                raise PlaybackError(str(exc)) from None
    if isinstance(trajectory, (str, os.PathLike)):
        path = bpy.path.abspath(str(trajectory)) if str(trajectory).startswith("//") \
            else str(trajectory)
        try:
            return read_trajectory_csv(Path(path))
        except TrajectoryCsvError as exc:
            raise PlaybackError(str(exc)) from None
    return list(trajectory)


# pyserial URL schemes that open a network connection (the others are local devices or tests).
NETWORK_SCHEMES = ("socket://", "rfc2217://")


def online_access() -> bool:
    """Blender's Preferences > System > Allow Online Access (4.2+; older Blenders have none)."""
    return bool(getattr(bpy.app, "online_access", True))


def _open(port: str, baud: int) -> serial.Serial:
    try:
        import serial
    except ImportError:
        raise PlaybackError(NO_PYSERIAL) from None
    if port.lower().startswith(NETWORK_SCHEMES) and not online_access():
        raise PlaybackError(f"{port}: a network port, and Blender's online access is off "
                            "(Preferences > System > Allow Online Access)")
    try:
        return serial.serial_for_url(port, baudrate=baud, write_timeout=1.0)
    except (serial.SerialException, ValueError, OSError) as exc:
        raise PlaybackError(f"{port}: cannot open ({exc})") from None


class HardwarePlayback:
    """One trajectory streaming to one controller; see the module docstring."""

    def __init__(self, scene: Any, serial_port: serial.Serial, protocol: str,
                 table: FrameTable, duration_s: float, multi_target: bool = False,
                 speed_us_s: float = 0.0, acceleration: int = 0) -> None:
        self.scene_name = scene.name_full
        self.port = serial_port
        self.port_name = str(serial_port.port)
        self.protocol = protocol
        self.table = table
        self.duration_s = duration_s
        self.last_frame: int | None = None
        self._error: str | None = None
        self.notes: list[str] = []  # about the device, for the user (the errors it had before)
        self.device_errors: str | None = None  # what the Maestro reported at the end
        self._answers = self._stopped = False
        maestro, ssc32, errors, _ = hardware()
        self._error_names, self._hardware_error = maestro.error_names, errors.HardwareError
        if protocol == "maestro":
            link: Any = maestro.MaestroLink(serial_port, multi_target=multi_target)
            self._errors_before(link)  # HardwareError: caller
            link.set_limits(table.channels, speed_us_s, acceleration)
        else:
            link = ssc32.Ssc32Link(serial_port)
        self.link = link
        check = self._errors_during if protocol == "maestro" and self._answers else None
        self.streamer = FrameStreamer(link, name=f"bendit-{protocol}", check=check)

    def _errors_before(self, link: Any) -> None:
        """Get Errors before playing (which clears them), as ``bendit stream`` does: a Maestro
        sends its servos home on every error, so errors during playback are read while it plays
        and at its end."""
        errors = link.read_errors()
        self._answers = errors is not None
        if errors is None:
            self.notes.append(f"The Maestro on {self.port_name} did not answer Get Errors (its TX not "
                              "connected?): errors during playback cannot be reported")
        elif errors:
            self.notes.append(f"The Maestro on {self.port_name} had {', '.join(self._error_names(errors))} "
                              "from before this playback (now cleared)")

    def _errors_during(self) -> str | None:
        """On the worker thread, now and then: the Maestro's errors as the message that ends the
        playback (each sent its servos home), or None."""
        errors = self.link.read_errors()
        return self._errors_message(errors) if errors else None

    def _errors_message(self, errors: int) -> str:
        return (f"Maestro on {self.port_name}: {', '.join(self._error_names(errors))} during playback; on "
                "each error the Maestro sent its servos to their home positions")

    def _errors_after(self) -> None:
        if not self._answers or self.error is not None:
            return
        try:
            errors = self.link.read_errors()
        except self._hardware_error:  # the port failing now: the motion was sent; stopping must not raise
            return
        if errors:
            self.device_errors = self._errors_message(errors)

    @property
    def error(self) -> str | None:
        return self._error or self.streamer.error

    @property
    def active(self) -> bool:
        return self in SESSIONS and self.error is None

    def step(self, frame: int) -> dict[int, float] | None:
        """Queue ``frame``'s pulses (channel → µs); None when the frame has none.
        Raises :class:`PlaybackError` (and stops) once the device has failed."""
        if self.error is not None:
            message = self.error
            self.stop()
            raise PlaybackError(message)
        if self not in SESSIONS:
            raise PlaybackError(f"Playback on {self.port_name} has stopped")
        targets = self.table.targets_at(frame)
        if targets is None:
            return None
        self.streamer.send(targets, self.duration_s)
        self.last_frame = frame
        return targets

    def wait_sent(self, timeout: float = 2.0) -> bool:
        """Block until the queued frames went out (scripts and tests)."""
        return self.streamer.wait_idle(timeout)

    def stop(self) -> None:
        """End the session: stop the worker, read a Maestro's errors (``device_errors``), close
        the port. Safe to call twice."""
        if self in SESSIONS:
            SESSIONS.remove(self)
        if not SESSIONS:
            _remove_handler()
        self.streamer.close()
        if not self._stopped:
            self._stopped = True
            self._errors_after()
        try:
            self.port.close()
        except Exception:  # a vanished port may fail to close; it is gone either way
            pass


def play_on_hardware(scene: Any, port: str, protocol: str,
                     trajectory: str | os.PathLike | Sequence[ServoSample] | None = None, *,
                     baud: int = 9600, multi_target: bool = False, speed_us_s: float = 0.0,
                     acceleration: int = 0, send_current: bool = True) -> HardwarePlayback:
    """Start streaming ``scene``'s servo trajectory to the controller on ``port``.

    ``protocol`` is ``"maestro"`` or ``"ssc32"``; ``trajectory`` is ``None`` (the stored
    design result, as File > Export > Servo Trajectory would write it), a CSV path, or
    :class:`~bendit.servo.mapping.ServoSample` rows. ``port`` is a device path or pyserial
    URL. The Maestro's speed and acceleration limits are sent first (0: unlimited, as
    ``bendit stream``). With ``send_current`` the current frame is sent at once, so the
    servos start at the timeline's pose. From then on every frame change of the scene
    (``scene.frame_set``, the timeline playing, scrubbing) sends that frame until
    :meth:`HardwarePlayback.stop`. Raises :class:`PlaybackError` (nothing opened or changed)
    when the trajectory, the port or the first write fails.
    """
    if protocol not in PROTOCOLS:
        raise PlaybackError(f"Unknown protocol {protocol!r}; choose maestro or ssc32")
    if not port:
        raise PlaybackError("Choose a serial port first (refresh the list, or type one)")
    if any(s.port_name == port for s in SESSIONS):
        raise PlaybackError(f"{port} is already playing")
    table = FrameTable.from_samples(load_trajectory(scene, trajectory))
    duration_s = 1.0 / scene_fps(scene)
    check_encodable(table, protocol, duration_s)
    serial_port = _open(port, baud)
    try:
        session = HardwarePlayback(scene, serial_port, protocol, table, duration_s,
                                   multi_target, speed_us_s, acceleration)
    except Exception as exc:  # HardwareError from the Maestro's limits: the device is away
        serial_port.close()
        raise PlaybackError(str(exc)) from None
    SESSIONS.append(session)
    _add_handler()
    if send_current:
        session.step(scene.frame_current)
    return session


def stop_all() -> None:
    for session in list(SESSIONS):
        session.stop()


def _on_frame_change(scene: Any, _depsgraph: Any = None) -> None:
    """frame_change_post: send the new frame to every session of this scene; never raises."""
    for session in list(SESSIONS):
        if session.scene_name != scene.name_full:
            continue
        try:
            session.step(scene.frame_current)
        except Exception as exc:  # a handler must not raise; the error stays on the session
            if session.error is None:
                session._error = str(exc)
            session.stop()


def _add_handler() -> None:
    if _on_frame_change not in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.append(_on_frame_change)


def _remove_handler() -> None:
    while _on_frame_change in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.remove(_on_frame_change)
