"""Lynxmotion SSC-32/SSC-32U group moves (User Guide pp. 24–34; notes-fabrication.md §4).

``#<ch>P<pw>#<ch>P<pw>...T<ms>\\r``: channels 0–31, pulse widths 500–2500 µs, and one time
for the whole group (at most 65535 ms): all servos start and arrive together when the
carriage return arrives. ``Q\r`` (query movement status) is answered ``.`` (done) or ``+``
(moving): whether a board is there, at this baud rate.
"""

from __future__ import annotations

import serial

from .errors import SERIAL_FAILURES, HardwareError
from .limits import ControllerLimits
from .replies import query

MIN_US, MAX_US = 500, 2500
MAX_TIME_MS = 65535
QUERY_STATUS = b"Q\r"
ANSWER_TIMEOUT_S = 0.25
LIMITS = ControllerLimits("SSC-32", channel_count=32, min_us=MIN_US, max_us=MAX_US,
                          pulse_step_us=1.0, max_move_ms=MAX_TIME_MS)


def group_move(targets: dict[int, float], time_ms: int | None = None) -> bytes:
    """One group-move command for ``targets`` (channel → µs), optionally timed."""
    parts = []
    for channel, pulse_us in sorted(targets.items()):
        if not LIMITS.channel_fits(channel):
            raise ValueError(f"SSC-32 channel {channel} is not in 0..31")
        if not LIMITS.pulse_fits(pulse_us):
            raise ValueError(f"SSC-32 pulse {pulse_us:g} us is not in {MIN_US}..{MAX_US}")
        parts.append(f"#{channel}P{round(pulse_us)}")
    if time_ms is not None:
        if not 0 <= time_ms <= MAX_TIME_MS:
            raise ValueError(f"SSC-32 move time {time_ms} ms is not in 0..{MAX_TIME_MS}")
        parts.append(f"T{time_ms}")
    return ("".join(parts) + "\r").encode("ascii")


def frame_command(targets: dict[int, float], duration_s: float) -> bytes:
    """A frame as a group move lasting ``duration_s``, so servos glide between frames."""
    return group_move(targets, round(duration_s * 1e3))


class Ssc32Link:
    """Sends each frame as a group move lasting one frame, so servos glide between frames."""

    def __init__(self, port: serial.Serial) -> None:
        self.port = port

    def send_frame(self, targets: dict[int, float], duration_s: float) -> None:
        try:
            self.port.write(frame_command(targets, duration_s))
            self.port.flush()
        except SERIAL_FAILURES as exc:
            raise HardwareError(f"SSC-32 on {self.port.port}: write failed ({exc})") from None

    def answers(self) -> bool:
        """Whether the board answers a movement-status query (``.`` or ``+``) in time."""
        try:
            reply = query(self.port, QUERY_STATUS, 1, ANSWER_TIMEOUT_S)
        except SERIAL_FAILURES as exc:
            raise HardwareError(f"SSC-32 on {self.port.port}: querying it failed ({exc})") from None
        return reply in (b".", b"+")
