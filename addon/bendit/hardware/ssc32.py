"""Lynxmotion SSC-32/SSC-32U group moves (User Guide pp. 24–34; notes-fabrication.md §4).

``#<ch>P<pw>#<ch>P<pw>...T<ms>\\r``: channels 0–31, pulse widths 500–2500 µs, and one time
for the whole group (at most 65535 ms): all servos start and arrive together when the
carriage return arrives.
"""

from __future__ import annotations

import serial

from .errors import SERIAL_FAILURES, HardwareError

MIN_US, MAX_US = 500, 2500
MAX_TIME_MS = 65535


def group_move(targets: dict[int, float], time_ms: int | None = None) -> bytes:
    """One group-move command for ``targets`` (channel → µs), optionally timed."""
    parts = []
    for channel, pulse_us in sorted(targets.items()):
        if not 0 <= channel <= 31:
            raise ValueError(f"SSC-32 channel {channel} is not in 0..31")
        pulse = round(pulse_us)
        if not MIN_US <= pulse <= MAX_US:
            raise ValueError(f"SSC-32 pulse {pulse} us is not in {MIN_US}..{MAX_US}")
        parts.append(f"#{channel}P{pulse}")
    if time_ms is not None:
        if not 0 <= time_ms <= MAX_TIME_MS:
            raise ValueError(f"SSC-32 move time {time_ms} ms is not in 0..{MAX_TIME_MS}")
        parts.append(f"T{time_ms}")
    return ("".join(parts) + "\r").encode("ascii")


class Ssc32Link:
    """Sends each frame as a group move lasting one frame, so servos glide between frames."""

    def __init__(self, port: serial.Serial) -> None:
        self.port = port

    def send_frame(self, targets: dict[int, float], duration_s: float) -> None:
        try:
            self.port.write(group_move(targets, round(duration_s * 1e3)))
            self.port.flush()
        except SERIAL_FAILURES as exc:
            raise HardwareError(f"SSC-32 on {self.port.port}: write failed ({exc})") from None
