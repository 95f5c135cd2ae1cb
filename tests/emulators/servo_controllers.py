"""Emulated Pololu Maestro (compact protocol) and SSC-32 that decode what they receive."""

from __future__ import annotations

import re
from dataclasses import dataclass

from .pty_device import PtyDevice


@dataclass(frozen=True)
class Received:
    t: float  # arrival, time.monotonic()
    channel: int
    pulse_us: float
    time_ms: int | None = None  # SSC-32 group time


class MaestroEmulator(PtyDevice):
    """Decodes 84 (target), 87 (speed), 89 (accel) and 9F (multi-target)."""

    LENGTHS = {0x84: 4, 0x87: 4, 0x89: 4}

    def __init__(self) -> None:
        super().__init__()
        self.targets: list[Received] = []
        self.speeds: dict[int, int] = {}
        self.accelerations: dict[int, int] = {}
        self._pending = b""

    def on_bytes(self, data: bytes, t: float) -> None:
        buffer = self._pending + data
        while buffer:
            command = buffer[0]
            if command == 0x9F:
                if len(buffer) < 3 or len(buffer) < 3 + 2 * buffer[1]:
                    break
                count, first = buffer[1], buffer[2]
                for k in range(count):
                    lo, hi = buffer[3 + 2 * k], buffer[4 + 2 * k]
                    self.targets.append(Received(t, first + k, (lo | hi << 7) / 4))
                buffer = buffer[3 + 2 * count:]
                continue
            size = self.LENGTHS.get(command)
            if size is None:
                raise AssertionError(f"Maestro emulator: unknown command byte {command:#x}")
            if len(buffer) < size:
                break
            channel, value = buffer[1], buffer[2] | buffer[3] << 7
            if command == 0x84:
                self.targets.append(Received(t, channel, value / 4))
            elif command == 0x87:
                self.speeds[channel] = value
            else:
                self.accelerations[channel] = value
            buffer = buffer[size:]
        self._pending = buffer


class Ssc32Emulator(PtyDevice):
    """Decodes ``#<ch>P<pw>...T<ms>\\r`` group moves."""

    def __init__(self) -> None:
        super().__init__()
        self.targets: list[Received] = []
        self._pending = b""

    def on_bytes(self, data: bytes, t: float) -> None:
        self._pending += data
        while b"\r" in self._pending:
            command, self._pending = self._pending.split(b"\r", 1)
            text = command.decode("ascii")
            match = re.fullmatch(r"((?:#\d+P\d+)+)(?:T(\d+))?", text)
            if match is None:
                raise AssertionError(f"SSC-32 emulator: bad command {text!r}")
            time_ms = int(match.group(2)) if match.group(2) else None
            for channel, pulse in re.findall(r"#(\d+)P(\d+)", match.group(1)):
                self.targets.append(Received(t, int(channel), float(pulse), time_ms))
