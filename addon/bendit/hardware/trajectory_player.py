"""Plays a servo trajectory (servo/trajectory_csv.py) in real time over a servo controller.

Frame k is sent when ``time_s`` of frame k has elapsed since the first frame (so the playback
runs at the file's own fps, and a late frame is sent at once rather than shifting the rest). A
frame whose successor is already due when its turn comes (the host stalled) is skipped, not
sent: a burst of stale frames would only queue on the link behind the one that matters. The
last frame is always sent. Between frames ``check`` runs now and then (a controller's error
register), so a fault stops the stream when it happens: every half second where a frame's wait
leaves it room, and after a second and a half regardless (at 40 fps and more no wait does; the
frame after it may then be late).
Each pulse is clamped to its row's [min_us, max_us] before it is sent, whatever the file says.

Before anything is sent, the whole trajectory is checked against the controller
(``playback_problem``: channels, clamped pulses and move times in its range) and against the
link (``link_problem``): a frame must go over the wire in at most 90 % of the time to the next
frame, else every frame is later than the one before and lateness builds up.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from ..servo.mapping import ServoSample
from .errors import HardwareError
from .limits import ControllerLimits

BITS_PER_BYTE = 10  # 8N1: start bit, 8 data bits, stop bit
CHECK_EVERY_S = 0.5  # how often ``check`` runs where a frame's wait leaves it room
CHECK_ROOM_S = 0.03  # the wait before a frame that a check may take
CHECK_AT_LATEST_S = 1.5  # beyond this a check runs anyway (at high fps no wait leaves room)
# Slack left on the link, so that a frame the host's scheduler sent late is caught up.
LINK_USE_LIMIT = 0.9


@dataclass(frozen=True)
class PlayerFrame:
    frame: int
    time_s: float
    targets: dict[int, float]  # channel → pulse (µs), already clamped


class FrameLink(Protocol):
    def send_frame(self, targets: dict[int, float], duration_s: float) -> None: ...


def clamped_pulse(sample: ServoSample) -> float:
    """The pulse that is sent for a row: its pulse_us within its [min_us, max_us]."""
    assert sample.min_us is not None and sample.max_us is not None
    return min(max(sample.pulse_us, sample.min_us), sample.max_us)


def player_frames(samples: list[ServoSample]) -> list[PlayerFrame]:
    """Group rows by frame and clamp each pulse to its limits; two rows of a frame on one
    channel, rows of a frame at different times, two frames at one time and limits the wrong
    way round are errors."""
    grouped: dict[int, PlayerFrame] = {}
    owners: dict[tuple[int, int], str] = {}
    for sample in samples:
        if sample.channel is None or sample.min_us is None or sample.max_us is None:
            raise HardwareError(f"frame {sample.frame}, cable {sample.cable}: the row has no "
                                "channel/min_us/max_us (write the file with `bendit servo`)")
        if sample.min_us > sample.max_us:
            raise HardwareError(f"frame {sample.frame}, cable {sample.cable}: min_us {sample.min_us:g} "
                                f"is above max_us {sample.max_us:g}")
        frame = grouped.setdefault(sample.frame, PlayerFrame(sample.frame, sample.time_s, {}))
        if sample.time_s != frame.time_s:
            raise HardwareError(f"frame {sample.frame}: its rows give two times, {frame.time_s:g} s "
                                f"and {sample.time_s:g} s (cable {sample.cable})")
        if sample.channel in frame.targets:  # two cables on one servo: one row would be lost
            other = owners[(sample.frame, sample.channel)]
            raise HardwareError(f"frame {sample.frame}: cables {other} and {sample.cable} are both on "
                                f"channel {sample.channel} (give each cable its own servo)")
        owners[(sample.frame, sample.channel)] = sample.cable
        frame.targets[sample.channel] = clamped_pulse(sample)
    frames = sorted(grouped.values(), key=lambda f: f.time_s)
    for before, after in zip(frames, frames[1:], strict=False):
        if after.time_s == before.time_s:  # the player would always skip the first of them
            raise HardwareError(f"frames {before.frame} and {after.frame} are both at {after.time_s:g} s")
    return frames


def move_durations(frames: list[PlayerFrame]) -> list[float]:
    """Each frame's move lasts until the next frame is due; the last one as long as the one
    before it."""
    durations = []
    for index, frame in enumerate(frames):
        neighbour = frames[index + 1] if index + 1 < len(frames) else frames[index - 1]
        durations.append(abs(neighbour.time_s - frame.time_s))
    return durations


def _row_problems(samples: list[ServoSample], limits: ControllerLimits) -> list[str]:
    problems = []
    for sample in samples:
        where = f"frame {sample.frame}, cable {sample.cable}"
        if sample.channel is not None and not limits.channel_fits(sample.channel):
            problems.append(f"{where}: channel {sample.channel} is outside the {limits.name}'s "
                            f"0..{limits.channel_count - 1}")
        elif not limits.pulse_fits(pulse := clamped_pulse(sample)):
            problems.append(f"{where}: pulse {pulse:g} us is outside the {limits.name}'s "
                            f"{limits.pulse_range()} (the row's min_us..max_us is "
                            f"{sample.min_us:g}..{sample.max_us:g})")
    return problems


def _move_problems(frames: list[PlayerFrame], limits: ControllerLimits) -> list[str]:
    return [f"frame {frame.frame}: its move lasts {duration:g} s (until the next frame), longer "
            f"than the {limits.name}'s longest move time of {limits.max_move_ms} ms"
            for frame, duration in zip(frames, move_durations(frames), strict=True)
            if not limits.move_fits(duration)]


def playback_problem(samples: list[ServoSample], frames: list[PlayerFrame],
                     limits: ControllerLimits) -> str | None:
    """The first reason the controller could not play the trajectory, and how many more there
    are; None if every row and move is within its range."""
    problems = _row_problems(samples, limits) + _move_problems(frames, limits)
    if not problems:
        return None
    others = len(problems) - 1
    more = f" (and {others} more problem{'s' * (others > 1)})" if others else ""
    return problems[0] + more


def link_problem(frames: list[PlayerFrame], encode: Callable[[PlayerFrame, float], bytes],
                 baud: int) -> str | None:
    """Why a serial link of ``baud`` (8N1) cannot carry the frames at their rate, else None.
    ``encode(frame, duration_s)`` gives the bytes sent for a frame."""
    for frame, after, duration in zip(frames, frames[1:], move_durations(frames), strict=False):
        size = len(encode(frame, duration))
        wire_s = size * BITS_PER_BYTE / baud
        interval = after.time_s - frame.time_s
        if wire_s > LINK_USE_LIMIT * interval:
            return (f"frame {frame.frame} is {size} bytes, {wire_s * 1e3:.1f} ms at {baud} baud, "
                    f"but the next frame is due {interval * 1e3:.1f} ms later (at most "
                    f"{LINK_USE_LIMIT:.0%} of it may be used)")
    return None


def play(frames: list[PlayerFrame], link: FrameLink,
         progress: Callable[[int, int], None] | None = None,
         clock: Callable[[], float] = time.monotonic,
         sleep: Callable[[float], None] = time.sleep,
         check: Callable[[], None] | None = None) -> int:
    """Send every frame at its time; each move lasts until the next frame is due. Returns the
    number of frames skipped because the next one was already due."""
    if not frames:
        return 0
    start = clock()
    due = [start + frame.time_s - frames[0].time_s for frame in frames]
    skipped, checked = 0, start
    for index, (frame, duration) in enumerate(zip(frames, move_durations(frames), strict=True)):
        wait, since = due[index] - clock(), clock() - checked
        if check is not None and (since >= CHECK_AT_LATEST_S or (wait >= CHECK_ROOM_S and since >= CHECK_EVERY_S)):
            check()
            checked = clock()
            wait = due[index] - checked
        if wait > 0:
            sleep(wait)
        if index + 1 < len(frames) and clock() >= due[index + 1]:
            skipped += 1
        else:
            link.send_frame(frame.targets, duration)
        if progress is not None:
            progress(index + 1, len(frames))
    return skipped
