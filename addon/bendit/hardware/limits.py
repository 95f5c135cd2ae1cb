"""What a servo controller accepts, so that a whole trajectory is checked before a byte is sent
(a value the encoder refused halfway through playback would stop the servos mid-motion)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ControllerLimits:
    name: str  # as it appears in messages: "Maestro", "SSC-32"
    channel_count: int  # channels 0..channel_count-1
    min_us: float  # pulses the encoder accepts, after rounding to pulse_step_us
    max_us: float
    pulse_step_us: float  # the encoder's resolution: 1 µs (SSC-32), 0.25 µs (Maestro)
    max_move_ms: int | None = None  # longest timed group move; None: moves are not timed

    def channel_fits(self, channel: int) -> bool:
        return 0 <= channel < self.channel_count

    def pulse_fits(self, pulse_us: float) -> bool:
        if not math.isfinite(pulse_us):
            return False
        sent = round(pulse_us / self.pulse_step_us) * self.pulse_step_us
        return self.min_us <= sent <= self.max_us

    def move_fits(self, duration_s: float) -> bool:
        return self.max_move_ms is None or round(duration_s * 1e3) <= self.max_move_ms

    def pulse_range(self) -> str:
        return f"{self.min_us:g}..{self.max_us:g} us"
