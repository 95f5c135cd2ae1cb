"""Plays a servo trajectory (servo/trajectory_csv.py) in real time over a servo controller.

Frame k is sent when ``time_s`` of frame k has elapsed since the first frame (so the playback
runs at the file's own fps, and a late frame is sent at once rather than shifting the rest).
Each pulse is clamped to its row's [min_us, max_us] before it is sent, whatever the file says.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from ..servo.mapping import ServoSample
from .errors import HardwareError


@dataclass(frozen=True)
class PlayerFrame:
    frame: int
    time_s: float
    targets: dict[int, float]  # channel → pulse (µs), already clamped


class FrameLink(Protocol):
    def send_frame(self, targets: dict[int, float], duration_s: float) -> None: ...


def player_frames(samples: list[ServoSample]) -> list[PlayerFrame]:
    """Group rows by frame and clamp each pulse to its limits."""
    grouped: dict[int, PlayerFrame] = {}
    for sample in samples:
        if sample.channel is None or sample.min_us is None or sample.max_us is None:
            raise HardwareError(f"frame {sample.frame}, cable {sample.cable}: the row has no "
                                "channel/min_us/max_us (write the file with `bendit servo`)")
        frame = grouped.setdefault(sample.frame, PlayerFrame(sample.frame, sample.time_s, {}))
        frame.targets[sample.channel] = min(max(sample.pulse_us, sample.min_us), sample.max_us)
    return sorted(grouped.values(), key=lambda f: f.time_s)


def play(frames: list[PlayerFrame], link: FrameLink,
         progress: Callable[[int, int], None] | None = None,
         clock: Callable[[], float] = time.monotonic,
         sleep: Callable[[float], None] = time.sleep) -> None:
    """Send every frame at its time; each move lasts until the next frame is due."""
    if not frames:
        return
    start = clock()
    for index, frame in enumerate(frames):
        due = start + frame.time_s - frames[0].time_s
        wait = due - clock()
        if wait > 0:
            sleep(wait)
        neighbour = frames[index + 1] if index + 1 < len(frames) else frames[index - 1]
        duration = abs(neighbour.time_s - frame.time_s)
        link.send_frame(frame.targets, duration)
        if progress is not None:
            progress(index + 1, len(frames))
