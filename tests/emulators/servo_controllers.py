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
    """Decodes 84 (target), 87 (speed), 89 (accel) and 9F (multi-target); answers Get Errors
    (A1, or the Pololu form AA 0C 21) with ``errors``, low byte first, and clears it.
    ``error_after``: (n, bits) sets those error bits once n targets have arrived; ``silent``:
    never answers (a Maestro whose TX is not wired back)."""

    LENGTHS = {0x84: 4, 0x87: 4, 0x89: 4}

    def __init__(self, errors: int = 0, error_after: tuple[int, int] | None = None,
                 silent: bool = False) -> None:
        super().__init__()
        self.targets: list[Received] = []
        self.speeds: dict[int, int] = {}
        self.accelerations: dict[int, int] = {}
        self.errors, self.error_after, self.silent = errors, error_after, silent
        self.error_queries = 0
        self._pending = b""

    def _answer_errors(self) -> None:
        self.error_queries += 1
        if not self.silent:
            self.reply(bytes([self.errors & 0xFF, self.errors >> 8]))
        self.errors = 0

    def on_bytes(self, data: bytes, t: float) -> None:
        buffer = self._pending + data
        while buffer:
            command = buffer[0]
            if command == 0xA1:
                self._answer_errors()
                buffer = buffer[1:]
                continue
            if command == 0xAA:
                if len(buffer) < 3:
                    break
                assert buffer[1:3] == bytes([0x0C, 0x21]), f"Maestro emulator: Pololu command {buffer[:3]!r}"
                self._answer_errors()
                buffer = buffer[3:]
                continue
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
                if self.error_after is not None and len(self.targets) == self.error_after[0]:
                    self.errors |= self.error_after[1]
            elif command == 0x87:
                self.speeds[channel] = value
            else:
                self.accelerations[channel] = value
            buffer = buffer[size:]
        self._pending = buffer


class Ssc32Emulator(PtyDevice):
    """Decodes ``#<ch>P<pw>...T<ms>\\r`` group moves; answers ``Q\\r`` with ``.`` unless ``silent``."""

    def __init__(self, silent: bool = False) -> None:
        super().__init__()
        self.targets: list[Received] = []
        self.silent = silent
        self.queries = 0
        self._pending = b""

    def on_bytes(self, data: bytes, t: float) -> None:
        self._pending += data
        while b"\r" in self._pending:
            command, self._pending = self._pending.split(b"\r", 1)
            text = command.decode("ascii")
            if text == "Q":
                self.queries += 1
                if not self.silent:
                    self.reply(b".")
                continue
            match = re.fullmatch(r"((?:#\d+P\d+)+)(?:T(\d+))?", text)
            if match is None:
                raise AssertionError(f"SSC-32 emulator: bad command {text!r}")
            time_ms = int(match.group(2)) if match.group(2) else None
            for channel, pulse in re.findall(r"#(\d+)P(\d+)", match.group(1)):
                self.targets.append(Received(t, int(channel), float(pulse), time_ms))
