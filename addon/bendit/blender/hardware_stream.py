"""Frame-by-frame servo streaming for the timeline: no bpy here at all.

:class:`FrameTable` answers "which pulses for timeline frame N" from a servo trajectory
(the rows of ``bendit servo``, grouped and clamped by :func:`bendit.hardware.trajectory_player.
player_frames`): a frame of the trajectory gives its own pulses; a frame between two
trajectory frames (a trajectory with the pose frames only) gives the linear blend of its
neighbours; a frame outside the trajectory's range gives nothing (the servos hold). Every
pulse is clamped to its channel's [min_us, max_us] again after blending.

:class:`FrameStreamer` owns the serial link on one worker thread fed by a queue, so a slow
or vanished device never blocks Blender's main thread. The first failure (a
:class:`~bendit.hardware.errors.HardwareError` from the link) is kept in ``error`` and ends
the worker; when more than :data:`MAX_BACKLOG` frames wait, the older ones are dropped so
the hardware stays in step with the timeline.
"""

from __future__ import annotations

import bisect
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # bendit.hardware needs pyserial, which Blender's Python may lack
    from ..hardware.trajectory_player import FrameLink, PlayerFrame
    from ..servo.mapping import ServoSample

PROTOCOLS = ("maestro", "ssc32")
MAX_BACKLOG = 8
CHECK_EVERY_S = 1.0  # a Maestro's error register is read this often while playing (one reply, ~1 ms)
NO_PYSERIAL = ("pyserial is not installed in Blender's Python: install it there "
               "(e.g. `<blender python> -m pip install pyserial`)")


class PlaybackError(RuntimeError):
    """Playback cannot start or went wrong; the message is meant for the status bar."""


def hardware() -> tuple:
    """``(maestro, ssc32, errors, trajectory_player)`` of bendit.hardware, imported on use so
    the add-on loads without pyserial; PlaybackError says how to get it."""
    try:
        from ..hardware import errors, maestro, ssc32, trajectory_player
    except ImportError as exc:
        if exc.name is not None and exc.name.split(".")[0] == "serial":
            raise PlaybackError(NO_PYSERIAL) from None
        raise
    return maestro, ssc32, errors, trajectory_player


@dataclass(frozen=True)
class FrameTable:
    frames: tuple[PlayerFrame, ...]  # sorted by frame number
    limits: dict[int, tuple[float, float]]  # channel → (min_us, max_us)

    @classmethod
    def from_samples(cls, samples: Sequence[ServoSample]) -> FrameTable:
        if not samples:
            raise PlaybackError("The servo trajectory is empty")
        _, _, errors, player = hardware()
        try:
            frames = player.player_frames(list(samples))
        except errors.HardwareError as exc:
            raise PlaybackError(str(exc)) from None
        limits = {s.channel: (float(s.min_us), float(s.max_us)) for s in samples
                  if s.channel is not None and s.min_us is not None and s.max_us is not None}
        return cls(tuple(sorted(frames, key=lambda f: f.frame)), limits)

    @property
    def channels(self) -> list[int]:
        return sorted(self.limits)

    @property
    def frame_range(self) -> tuple[int, int]:
        return self.frames[0].frame, self.frames[-1].frame

    def targets_at(self, frame: int) -> dict[int, float] | None:
        """Channel → pulse (µs) for timeline ``frame``; None outside the trajectory."""
        numbers = [f.frame for f in self.frames]
        index = bisect.bisect_left(numbers, frame)
        if index < len(numbers) and numbers[index] == frame:
            return dict(self.frames[index].targets)
        if index == 0 or index == len(numbers):
            return None
        before, after = self.frames[index - 1], self.frames[index]
        w = (frame - before.frame) / (after.frame - before.frame)
        blended = {}
        for channel in sorted(set(before.targets) | set(after.targets)):
            a = before.targets.get(channel, after.targets.get(channel))
            b = after.targets.get(channel, a)
            low, high = self.limits[channel]
            blended[channel] = min(max(a + (b - a) * w, low), high)
        return blended


def check_encodable(table: FrameTable, protocol: str, duration_s: float) -> None:
    """Encode every frame once, so a channel or pulse the controller cannot take is reported
    before playback starts rather than by the worker mid-way."""
    if protocol not in PROTOCOLS:
        raise PlaybackError(f"Unknown protocol {protocol!r}; choose maestro or ssc32")
    maestro, ssc32, _, _ = hardware()
    for frame in table.frames:
        try:
            if protocol == "ssc32":
                ssc32.group_move(frame.targets, frame_time_ms(duration_s))
            else:
                for channel, pulse in frame.targets.items():
                    maestro.set_target(channel, pulse)
        except ValueError as exc:
            raise PlaybackError(f"frame {frame.frame}: {exc}") from None


def frame_time_ms(duration_s: float) -> int:
    """The SSC-32 group-move time for one frame (what Ssc32Link sends)."""
    return round(duration_s * 1e3)


class FrameStreamer:
    """Sends ``(targets, duration_s)`` items through ``link`` on a worker thread."""

    def __init__(self, link: FrameLink, name: str = "bendit-hardware",
                 check: Callable[[], str | None] | None = None) -> None:
        self.link = link
        self._check = check  # run after a send, at most every CHECK_EVERY_S: a message ends the stream
        self._checked = time.monotonic()
        self._failures = (hardware()[2].HardwareError, ValueError)
        self.error: str | None = None
        self.sent = 0
        self.dropped = 0
        self._queued = 0
        self._closing = threading.Event()
        self._queue: queue.Queue[tuple[dict[int, float], float] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def send(self, targets: dict[int, float], duration_s: float) -> None:
        if self.error is not None:
            raise PlaybackError(self.error)
        if not self.alive:
            raise PlaybackError("The hardware stream has ended")
        self._queued += 1
        self._queue.put((dict(targets), duration_s))

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            if self._closing.is_set() or self._queue.qsize() > MAX_BACKLOG:  # stopping, or the device
                self.dropped += 1  # is slower than the timeline
                continue
            try:
                self.link.send_frame(*item)
                if self._check is not None and time.monotonic() - self._checked >= CHECK_EVERY_S:
                    self._checked = time.monotonic()
                    if (problem := self._check()) is not None:
                        self.error = problem
                        return
            except self._failures as exc:
                self.error = str(exc)
                return
            except Exception as exc:  # reported on the main thread, never a traceback
                self.error = f"{type(exc).__name__}: {exc}"
                return
            self.sent += 1

    def wait_idle(self, timeout: float = 2.0) -> bool:
        """Wait until every queued frame was sent or dropped, or the worker ended."""
        deadline = time.monotonic() + timeout
        while self.alive and self.sent + self.dropped < self._queued:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.002)
        return True

    def close(self, timeout: float = 2.0) -> None:
        """Stop the worker: frames still queued are dropped; a write blocked on the device is
        cancelled if it outlasts ``timeout``, so no thread is left writing when the port closes
        (or when Blender quits)."""
        self._closing.set()
        self._queue.put(None)
        self._thread.join(timeout)
        port = getattr(self.link, "port", None)
        if self._thread.is_alive() and hasattr(port, "cancel_write"):
            port.cancel_write()
            self._thread.join(timeout)
