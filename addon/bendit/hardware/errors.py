"""The error raised when a device misbehaves, rejects a command or goes away."""

from __future__ import annotations


class HardwareError(RuntimeError):
    """A serial device failed: the message names the port or the program line."""
