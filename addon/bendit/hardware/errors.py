"""The error raised when a device misbehaves, rejects a command or goes away."""

from __future__ import annotations

import serial

try:  # POSIX: pyserial's flush (tcdrain) on a hung-up port raises termios.error, not OSError
    from termios import error as _TermiosError

    SERIAL_FAILURES: tuple[type[Exception], ...] = (serial.SerialException, OSError,
                                                    _TermiosError)
except ImportError:  # Windows
    SERIAL_FAILURES = (serial.SerialException, OSError)


class HardwareError(RuntimeError):
    """A serial device failed: the message names the port or the program line."""
