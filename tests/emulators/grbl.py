"""Emulated GRBL 1.1: banner, ``ok`` per line, ``error:N`` for a chosen bad line, ``?``
status (``Run`` for a few polls after each motion line, then ``Idle``), optional vanishing
after a number of lines, or silence; a reset (banner again, nothing acknowledged) on a chosen
line, or a lost ``ok`` for one. ``M0`` holds (``Hold:0``) until a cycle start ``~`` (the
``press_cycle_start`` method is the machine's own button), and is acknowledged only then, as
GRBL 1.1 does. ``$C`` enters check mode (status ``Check``, nothing moves), ``$SLP`` sleep (status
``Sleep``; no later line is acknowledged); ``state`` set by a test fixes the status's state. The
X position advances by 1 with each ``Run`` status. ``$H`` homes for ``homing_s``, answering
nothing meanwhile (not even ``?``), then ``ok``."""

from __future__ import annotations

import threading

from .pty_device import PtyDevice

BANNER = b"Grbl 1.1h ['$' for help]\r\n"


class GrblEmulator(PtyDevice):
    def __init__(self, bad_line: str | None = None, error_code: int = 20,
                 vanish_after: int | None = None, banner_on_start: bool = True,
                 silent: bool = False, busy_polls: int = 2, banner_delay_s: float = 0.0,
                 reset_on_line: str | None = None, lose_ok_on_line: str | None = None,
                 homing_s: float = 0.0) -> None:
        super().__init__()
        self.bad_line = bad_line
        self.error_code = error_code
        self.vanish_after = vanish_after
        self.banner_on_start = banner_on_start
        self.silent = silent
        self.busy_polls = busy_polls
        self.banner_delay_s = banner_delay_s  # lets a command open the port first
        self.reset_on_line = reset_on_line
        self.lose_ok_on_line = lose_ok_on_line
        self.homing_s = homing_s
        self.homing = False
        self.lines: list[str] = []
        self.status_queries = 0
        self.soft_resets = 0
        self._busy = 0
        self._pending = b""
        self.held = False
        self.cycle_starts = 0
        self.state: str | None = None  # a fixed state (Check, Sleep, ...) instead of Run/Idle
        self.x = 0.0

    def start(self) -> GrblEmulator:
        super().start()
        if self.banner_on_start and not self.silent:
            threading.Timer(self.banner_delay_s, self.reply,
                            [BANNER + b"[MSG:'$H'|'$X' to unlock]\r\n"]).start()
        return self

    def on_bytes(self, data: bytes, t: float) -> None:
        if self.silent:
            return
        for byte in data:
            if byte == ord("?") and self.homing:  # GRBL's homing cycle serves no status reports
                continue
            if byte == ord("?"):
                self.status_queries += 1
                self.reply(f"<{self._status()}|MPos:{self.x:.3f},0.000,0.000|FS:0,0>\r\n".encode())
            elif byte == ord("~"):
                self.cycle_starts += 1
                self.press_cycle_start()
            elif byte == 0x18:
                self.soft_resets += 1
                self.state = None  # a reset ends check mode and sleep
                self.reply(BANNER)
            elif byte == ord("\n"):
                self._line(self._pending.decode("ascii").strip())
                self._pending = b""
            elif not self.closed:
                self._pending += bytes([byte])

    def _status(self) -> str:
        if self.held or self.state is not None:
            return "Hold:0" if self.held else str(self.state)
        if self._busy > 0:
            self._busy -= 1
            self.x += 1.0
            return "Run"
        return "Idle"

    def _line(self, line: str) -> None:
        if not line:
            self.reply(b"ok\r\n")
            return
        self.lines.append(line)
        if self.state == "Sleep":  # only a reset wakes it
            return
        if self.vanish_after is not None and len(self.lines) >= self.vanish_after:
            self.vanish()
            return
        if line == self.reset_on_line:  # a brown-out or the reset button: it reboots
            self.reply(b"\r\n" + BANNER)
            return
        if line == self.lose_ok_on_line:
            return
        if line == self.bad_line:
            self.reply(f"error:{self.error_code}\r\n".encode())
            return
        if line == "M0":
            self.held = True
            return
        if line.upper().startswith("$H"):  # GRBL upper-cases a line
            self.homing = True
            threading.Timer(self.homing_s, self._homed).start()
            return
        if line in ("$C", "$SLP"):
            self.state = "Check" if line == "$C" else "Sleep"
        elif line.startswith("G1") and self.state != "Check":
            self._busy = self.busy_polls
        self.reply(b"ok\r\n")

    def _homed(self) -> None:
        self.homing = False
        self.reply(b"ok\r\n")

    def press_cycle_start(self) -> None:
        """Resume a program pause: its ``ok`` comes now."""
        if self.held:
            self.held = False
            self.reply(b"ok\r\n")
