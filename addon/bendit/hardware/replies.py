"""Asking a serial device something and reading its short reply within a deadline."""

from __future__ import annotations

import serial


def query(port: serial.Serial, command: bytes, size: int, timeout_s: float) -> bytes:
    """Send ``command`` (stale input dropped first, so an old reply is not taken for its) and
    read up to ``size`` bytes within ``timeout_s``; the port's own timeout is put back. Serial
    failures propagate (the caller names the device)."""
    port.reset_input_buffer()
    port.write(command)
    port.flush()
    timeout, port.timeout = port.timeout, timeout_s
    try:
        return port.read(size)
    finally:
        port.timeout = timeout
