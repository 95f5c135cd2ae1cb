"""Pololu Maestro compact protocol (pololu.com/docs/0J40/5.e; notes-fabrication.md §4).

Targets are in quarter-microseconds, sent as two 7-bit bytes, low first:
set target ``84 ch lo hi`` (1500 µs on channel 2 = ``84 02 70 2E``), speed ``87 ch lo hi``
(units of 0.25 µs/10 ms = 25 µs/s), acceleration ``89 ch lo hi`` (0–255), and on the Mini
12/18/24 only, set multiple targets ``9F N first (lo hi)×N`` for N contiguous channels.
The Maestro clamps targets to each channel's Min/Max set in Control Center.
"""

from __future__ import annotations

from collections.abc import Sequence

import serial

from .errors import SERIAL_FAILURES, HardwareError

SET_TARGET = 0x84
SET_SPEED = 0x87
SET_ACCELERATION = 0x89
SET_MULTIPLE_TARGETS = 0x9F
US_PER_S_PER_SPEED_UNIT = 25.0


def _seven_bit_pair(value: int, what: str) -> bytes:
    if not 0 <= value < 1 << 14:
        raise ValueError(f"{what} {value} does not fit in 14 bits")
    return bytes([value & 0x7F, (value >> 7) & 0x7F])


def _channel(channel: int) -> int:
    if not 0 <= channel <= 23:
        raise ValueError(f"Maestro channel {channel} is not in 0..23")
    return channel


def quarter_us(pulse_us: float) -> int:
    return round(pulse_us * 4.0)


def set_target(channel: int, pulse_us: float) -> bytes:
    """``84 ch lo hi``; a pulse of 0 turns the channel's pulses off."""
    return bytes([SET_TARGET, _channel(channel)]) + _seven_bit_pair(quarter_us(pulse_us), "target")


def set_speed(channel: int, us_per_s: float) -> bytes:
    """``87 ch lo hi``: limit the pulse's rate of change; 0 means unlimited."""
    units = round(us_per_s / US_PER_S_PER_SPEED_UNIT)
    return bytes([SET_SPEED, _channel(channel)]) + _seven_bit_pair(units, "speed")


def set_acceleration(channel: int, units: int) -> bytes:
    """``89 ch lo hi`` with units of 0.25 µs/10 ms/80 ms (0–255); 0 means unlimited."""
    if not 0 <= units <= 255:
        raise ValueError(f"Maestro acceleration {units} is not in 0..255")
    return bytes([SET_ACCELERATION, _channel(channel)]) + _seven_bit_pair(units, "acceleration")


def set_multiple_targets(first_channel: int, pulses_us: Sequence[float]) -> bytes:
    """``9F N first (lo hi)×N`` for channels first..first+N−1 (Mini 12/18/24 only)."""
    _channel(first_channel + len(pulses_us) - 1)
    body = b"".join(_seven_bit_pair(quarter_us(p), "target") for p in pulses_us)
    return bytes([SET_MULTIPLE_TARGETS, len(pulses_us), _channel(first_channel)]) + body


class MaestroLink:
    """Sends a frame of targets as one set-target command per channel (works on every
    Maestro), or with ``multi_target`` as one multi-target command when the channels are
    contiguous (Mini 12/18/24 only: the Micro does not know it)."""

    def __init__(self, port: serial.Serial, multi_target: bool = False) -> None:
        self.port = port
        self.multi_target = multi_target

    def set_limits(self, channels: list[int], speed_us_s: float, acceleration: int) -> None:
        """Speed and acceleration limits per channel (0 = unlimited), sent before playing."""
        message = b"".join(set_speed(ch, speed_us_s) + set_acceleration(ch, acceleration)
                           for ch in channels)
        self._write(message)

    def send_frame(self, targets: dict[int, float], duration_s: float) -> None:
        channels = sorted(targets)
        if self.multi_target and channels == list(range(channels[0], channels[0] + len(channels))):
            self._write(set_multiple_targets(channels[0], [targets[ch] for ch in channels]))
        else:
            self._write(b"".join(set_target(ch, targets[ch]) for ch in channels))

    def _write(self, message: bytes) -> None:
        try:
            self.port.write(message)
            self.port.flush()
        except SERIAL_FAILURES as exc:
            raise HardwareError(f"Maestro on {self.port.port}: write failed ({exc})") from None
