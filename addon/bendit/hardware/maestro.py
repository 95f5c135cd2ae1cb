"""Pololu Maestro compact protocol (pololu.com/docs/0J40/5.e; notes-fabrication.md §4).

Targets are in quarter-microseconds, sent as two 7-bit bytes, low first:
set target ``84 ch lo hi`` (1500 µs on channel 2 = ``84 02 70 2E``), speed ``87 ch lo hi``
(units of 0.25 µs/10 ms = 25 µs/s; 0 = unlimited), acceleration ``89 ch lo hi`` (0–255), and
on the Mini 12/18/24 only, set multiple targets ``9F N first (lo hi)×N`` for N contiguous
channels. The Maestro clamps targets to each channel's Min/Max set in Control Center.

In the serial mode "UART, detect baud rate" the Maestro ignores its RX line until it has seen
the baud indication byte 0xAA. A lone 0xAA followed by a compact command would be an
interrupted packet, a serial protocol error, and every error sends the servos home (0J40 §4.e);
so the 0xAA goes out as the start of a whole Pololu-protocol Get Errors (``AA 0C 21``), which
is harmless on every port and mode (a Maestro with another device number ignores it, after
detecting the baud rate all the same).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import serial

from .errors import SERIAL_FAILURES, HardwareError
from .limits import ControllerLimits
from .replies import query

SET_TARGET = 0x84
SET_SPEED = 0x87
SET_ACCELERATION = 0x89
SET_MULTIPLE_TARGETS = 0x9F
GET_ERRORS = 0xA1  # replies with the error register, low byte first, and clears it
# The error register's bits (0J40 §4.b); any of them sends the servos to their home positions.
ERROR_BITS = ("serial signal error (a baud rate other than the Maestro's)", "serial overrun error",
              "serial RX buffer full", "serial CRC error", "serial protocol error", "serial timeout",
              "script stack error", "script call stack error", "script program counter error")
ANSWER_TIMEOUT_S = 0.25  # a Maestro answers a query within milliseconds, over USB or a UART
US_PER_S_PER_SPEED_UNIT = 25.0
MAX_SPEED_US_S = US_PER_S_PER_SPEED_UNIT * ((1 << 14) - 1)
MAX_ACCELERATION = 255
DEFAULT_DEVICE_NUMBER = 12
BAUD_INDICATION = bytes([0xAA, DEFAULT_DEVICE_NUMBER, 0xA1 & 0x7F])  # Pololu-form Get Errors
LIMITS = ControllerLimits("Maestro", channel_count=24, min_us=0.0,
                          max_us=((1 << 14) - 1) / 4.0, pulse_step_us=0.25)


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


def speed_units(us_per_s: float) -> int:
    """Maestro speed units (25 µs/s each) for a limit in µs/s, rounded to the nearest unit; a
    non-zero limit is at least 1 unit, because 0 would mean unlimited."""
    if not (math.isfinite(us_per_s) and 0.0 <= us_per_s <= MAX_SPEED_US_S):
        raise ValueError(f"Maestro speed {us_per_s:g} us/s is not in 0..{MAX_SPEED_US_S:g}")
    if us_per_s == 0.0:
        return 0
    return max(1, round(us_per_s / US_PER_S_PER_SPEED_UNIT))


def set_speed(channel: int, us_per_s: float) -> bytes:
    """``87 ch lo hi``: limit the pulse's rate of change; 0 means unlimited."""
    units = speed_units(us_per_s)
    return bytes([SET_SPEED, _channel(channel)]) + _seven_bit_pair(units, "speed")


def set_acceleration(channel: int, units: int) -> bytes:
    """``89 ch lo hi`` with units of 0.25 µs/10 ms/80 ms (0–255); 0 means unlimited."""
    if not 0 <= units <= MAX_ACCELERATION:
        raise ValueError(f"Maestro acceleration {units} is not in 0..{MAX_ACCELERATION}")
    return bytes([SET_ACCELERATION, _channel(channel)]) + _seven_bit_pair(units, "acceleration")


def set_multiple_targets(first_channel: int, pulses_us: Sequence[float]) -> bytes:
    """``9F N first (lo hi)×N`` for channels first..first+N−1 (Mini 12/18/24 only)."""
    _channel(first_channel + len(pulses_us) - 1)
    body = b"".join(_seven_bit_pair(quarter_us(p), "target") for p in pulses_us)
    return bytes([SET_MULTIPLE_TARGETS, len(pulses_us), _channel(first_channel)]) + body


def error_names(register: int) -> list[str]:
    """The errors a Get Errors reply reports, by name (an unknown bit by its number)."""
    return [ERROR_BITS[bit] if bit < len(ERROR_BITS) else f"error bit {bit}"
            for bit in range(16) if register >> bit & 1]


def frame_message(targets: dict[int, float], multi_target: bool = False) -> bytes:
    """A frame of targets: one set-target per channel, or with ``multi_target`` one
    multi-target command when the channels are contiguous."""
    channels = sorted(targets)
    if multi_target and channels == list(range(channels[0], channels[0] + len(channels))):
        return set_multiple_targets(channels[0], [targets[ch] for ch in channels])
    return b"".join(set_target(ch, targets[ch]) for ch in channels)


class MaestroLink:
    """Sends a frame of targets as one set-target command per channel (works on every
    Maestro), or with ``multi_target`` as one multi-target command when the channels are
    contiguous (Mini 12/18/24 only: the Micro does not know it)."""

    def __init__(self, port: serial.Serial, multi_target: bool = False) -> None:
        self.port = port
        self.multi_target = multi_target

    def detect_baud(self) -> int | None:
        """Send the baud indication (see the module notes); needed once, first, in the
        "UART, detect baud rate" serial mode. It is a Get Errors: returns its reply, as
        read_errors does."""
        return self._query(BAUD_INDICATION)

    def set_limits(self, channels: list[int], speed_us_s: float, acceleration: int) -> None:
        """Speed and acceleration limits per channel (0 = unlimited), sent before playing."""
        message = b"".join(set_speed(ch, speed_us_s) + set_acceleration(ch, acceleration)
                           for ch in channels)
        self._write(message)

    def send_frame(self, targets: dict[int, float], duration_s: float) -> None:
        self._write(frame_message(targets, self.multi_target))

    def read_errors(self) -> int | None:
        """Get Errors: the Maestro's error register (which it then clears), or None when it does
        not answer (its TX not wired back, or not a Maestro)."""
        return self._query(bytes([GET_ERRORS]))

    def _query(self, command: bytes) -> int | None:
        """A Get Errors reply (two bytes, low first) to ``command``; stale input dropped first."""
        try:
            reply = query(self.port, command, 2, ANSWER_TIMEOUT_S)
        except SERIAL_FAILURES as exc:
            raise HardwareError(f"Maestro on {self.port.port}: reading its errors failed ({exc})") from None
        return reply[0] | reply[1] << 8 if len(reply) == 2 else None

    def _write(self, message: bytes) -> None:
        try:
            self.port.write(message)
            self.port.flush()
        except SERIAL_FAILURES as exc:
            raise HardwareError(f"Maestro on {self.port.port}: write failed ({exc})") from None
