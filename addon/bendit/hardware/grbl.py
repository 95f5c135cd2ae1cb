"""Streaming G-code to GRBL by send-response (gnea/grbl interface notes; notes-fabrication §3).

Open the port (which resets an Arduino), wait for the ``Grbl 1.1x ['$' for help]`` banner
(sending a soft reset ``0x18`` if a running GRBL stays silent: no blank "wake-up" lines, whose
``ok`` replies could be taken for a program line's), then send one line at a time
and wait for its ``ok`` or ``error:N``. While waiting, ``?`` is polled at most 5 times a
second and the ``<...>`` status kept; after the last ``ok`` the job is done when the status
reads ``Idle``, ``Check`` (check mode ``$C``: nothing moves) or ``Sleep`` (``$SLP``). That final
wait is bounded too: a status that stays in another state without the position changing for
``timeout_s`` (nothing moves, yet the job does not end) is an error, except a hold (``Hold``,
``Door``), where the machine waits for its operator. An ``error:N`` or ``ALARM:N`` stops the
stream and names the program line (after an ``error:N`` the lines queued before it would still
run: the caller halts them).
Every wait has a silence timeout: a live GRBL answers ``?`` within milliseconds even while it
moves or holds at ``M0``, so only a device that says nothing for ``timeout_s`` times out. Homing
(``$H``) is the exception: GRBL answers nothing until it is done, so a pending ``$H`` waits up to
``homing_timeout_s`` (GRBL ends a homing that finds no switch itself, with ``ALARM:9``). A
GRBL that answers but stands ``Idle`` (or ``Check``, ``Sleep``) for ``timeout_s`` (plus a
``G4`` line's dwell) without acknowledging the line it was sent has lost that ``ok``: an error,
not an endless wait. Its banner coming again means it was reset (power, reset button), its
queue gone: the job is lost.
A serial exception or end of file (device unplugged) becomes a HardwareError. Lines holding a
real-time command character (``?``, ``!``, ``~``, ``0x18``) or another control character are
refused before anything is sent: GRBL would act on it mid-line.

A program pause ``M0`` (the exporter's "turn the wire by hand") holds GRBL (``Hold:0``) until a
cycle start ``~``, its ``ok`` only after that: when the status first reads ``Hold:0`` after an
``M0`` was sent, ``on_pause`` is told (with the line's comment, the instruction), and while it
holds ``resume`` is asked whether to send ``~``; the machine's own cycle-start button works too.

``halt`` stops a job that is cut short (Ctrl-C, SIGTERM): ``ok`` only means a line is queued,
so GRBL would go on through its planner queue. It sends feed hold ``!`` (a controlled stop that
keeps the position), waits until the status reads ``Hold:0`` (hold complete) or a standstill
(``Idle``, ``Check``, ``Sleep``), then sends a soft reset ``0x18``, which empties the queue so
that a later cycle start ``~`` cannot resume a half-sent program. A reset while still moving
loses the position (GRBL then wants ``$H``); that only happens if the hold is not confirmed
within ``hold_timeout_s``.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial

from .errors import SERIAL_FAILURES, HardwareError

MAX_LINE = 80  # GRBL rejects longer lines with error:11
HOMING_TIMEOUT_S = 60.0  # a homing cycle's search runs 1.5 x max travel at the seek rate
BANNER_SETTLE_S = 0.5  # after a banner, a second one may follow (a slow boot crossing our reset)
SOFT_RESET = b"\x18"
FEED_HOLD = b"!"
CYCLE_START = b"~"
STATUS_QUERY = b"?"
_STANDING = ("<Idle", "<Check", "<Sleep")  # nothing moves, nothing is queued to move: a job's end
_STOPPED = ("<Hold:0", "<Alarm", *_STANDING)
_OPERATOR_HOLDS = ("<Hold", "<Door")  # the machine waits for a person: no bound on the wait
ERROR_MEANINGS = {
    1: "expected a command letter", 2: "bad number format", 3: "invalid $ statement",
    9: "G-code locked out during alarm or jog (send $X or $H)", 11: "line too long",
    15: "travel exceeds soft limits", 20: "unsupported command", 22: "feed rate not set",
    33: "invalid motion target",
}
_COMMENT = re.compile(r"\([^)]*\)|;.*")
_PAUSE = re.compile(r"(?<![A-Z])M0*0(?![0-9.])", re.IGNORECASE)  # M0, M00 (G1X5M0 too): program pause
# GRBL ends a line at CR or LF only; str.splitlines would also split a comment at VT, FF,
# NEL or U+2028 and send the rest of it as a command.
_LINE_END = re.compile(r"\r\n|\r|\n")
_REAL_TIME = re.compile(r"[?!~\x00-\x08\x0a-\x1f\x7f]")  # real-time commands, control characters
_DWELL = re.compile(r"G0*4(?![0-9.]).*?P(\d+(?:\.\d*)?|\.\d+)", re.IGNORECASE)
# Alarms after which GRBL takes only a soft reset (limits: the position is lost, home again).
RESET_ALARMS = {1: "hard limit", 2: "soft limit", 3: "reset while in motion"}
LOCKED_OUT = 9  # error:9: G-code refused in alarm (or jog) state, so nothing of the job moved


class GrblRejected(HardwareError):
    """GRBL answered ``error:N``: the lines queued before it still run (halt stops them)."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class ProgramLine:
    number: int  # 1-based line number in the program file
    text: str  # stripped of comments and whitespace
    note: str = ""  # its comments' text (an M0's instruction to the operator)

    @property
    def pauses(self) -> bool:
        return _PAUSE.search(self.text) is not None

    @property
    def homes(self) -> bool:
        """``$H`` (or one axis, ``$HX``): GRBL upper-cases a line before it reads it."""
        return self.text.upper().startswith("$H")


def program_lines(text: str) -> list[ProgramLine]:
    """The lines to send: comments and blank lines dropped, lengths checked before sending.
    Comments may hold any text (rod names in Bend-It's own header); commands must be ASCII."""
    lines = []
    for number, raw in enumerate(_LINE_END.split(text), start=1):
        stripped = _COMMENT.sub("", raw).strip()
        if not stripped:
            continue
        if len(stripped) >= MAX_LINE:
            raise HardwareError(f"line {number}: {len(stripped)} characters; GRBL takes < 80")
        if not stripped.isascii():
            odd = next(ch for ch in stripped if not ch.isascii())
            raise HardwareError(f"line {number}: non-ASCII character {odd!r} in a command "
                                "(only comments may have them)")
        if odd := _REAL_TIME.search(stripped):
            raise HardwareError(f"line {number}: character {odd.group()!r} in a command is a GRBL real-time "
                                "command or a control character (only comments may have it)")
        note = " ".join(c.strip("();").strip() for c in _COMMENT.findall(raw)).strip()
        lines.append(ProgramLine(number, stripped, note))
    return lines


def _dwell_s(line: ProgramLine | None) -> float:
    """Seconds a ``G4 P..`` line dwells before its ``ok`` (GRBL stands Idle meanwhile)."""
    found = _DWELL.search(line.text) if line is not None else None
    return float(found.group(1)) if found else 0.0


def _alarm_message(reply: str, where: str) -> str:
    code = int(reply[6:]) if reply[6:].isdigit() else -1
    if code in RESET_ALARMS:
        return (f"GRBL raised {reply} ({RESET_ALARMS[code]}) while {where} was the last line sent (a move "
                "queued before it may have tripped it); the position is lost: reset GRBL (Ctrl-X), then home ($H)")
    return f"GRBL raised {reply} while {where} was the last line sent; send $X or $H to unlock"


def _state_and_position(status: str) -> tuple[str, str]:
    """``<Run|MPos:1.000,0.000,0.000|FS:600,0>``: ("Run", "MPos:1.000,0.000,0.000")."""
    fields = status.strip("<>").split("|")
    return fields[0], next((f for f in fields[1:] if f.startswith(("MPos:", "WPos:"))), "")


class _Stall:
    """How long the status has read one state at one position, a hold excepted (the operator's)."""

    def __init__(self, limit_s: float) -> None:
        self.limit_s = limit_s
        self.state = ""
        self._report: tuple[str, str] | None = None
        self._since: float | None = None

    def see(self, status: str, now: float) -> None:
        if status.startswith(_OPERATOR_HOLDS):
            self._report = self._since = None
        elif (report := _state_and_position(status)) != self._report:
            self._report, self._since, self.state = report, now, report[0]

    def over(self, now: float) -> bool:
        return self._since is not None and now - self._since >= self.limit_s


class GrblStreamer:
    def __init__(self, port: serial.Serial, timeout_s: float = 5.0, poll_interval_s: float = 0.2,
                 banner_timeout_s: float = 3.0, on_pause: Callable[[ProgramLine], None] | None = None,
                 resume: Callable[[], bool] | None = None, homing_timeout_s: float = HOMING_TIMEOUT_S) -> None:
        self.port = port
        self.homing_timeout_s = homing_timeout_s
        self.on_pause = on_pause
        self.resume = resume
        self._pause: ProgramLine | None = None  # the M0 sent and not yet resumed
        self._announced = False
        self.acknowledged = 0  # program lines GRBL has said ok to
        self.port.timeout = 0.05  # short reads, so every wait checks its own deadline
        self.timeout_s = timeout_s
        self.poll_interval_s = poll_interval_s
        self.banner_timeout_s = banner_timeout_s
        self.last_status = ""
        self.banner = ""
        self._buffer = b""

    def _name(self) -> str:
        return str(self.port.port)

    def _write(self, data: bytes, during: str) -> None:
        try:
            self.port.write(data)
            self.port.flush()
        except SERIAL_FAILURES as exc:
            raise HardwareError(f"GRBL on {self._name()} vanished {during}: {exc}") from None

    def _read_line(self, deadline: float, during: str) -> str | None:
        """One line from the device, or None if nothing complete arrived by ``deadline``."""
        while b"\n" not in self._buffer:
            if time.monotonic() >= deadline:
                return None
            try:
                chunk = self.port.read(self.port.in_waiting or 1)
            except SERIAL_FAILURES as exc:
                raise HardwareError(f"GRBL on {self._name()} vanished {during}: {exc}") from None
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode("ascii", errors="replace").strip()

    def connect(self) -> str:
        """Wait for the banner (soft-resetting once if none comes); returns it. A banner that
        comes just after the reset was sent may be the boot's, the reset's still to come: the
        last banner within BANNER_SETTLE_S of the one before counts."""
        for attempt in range(2):
            deadline = time.monotonic() + self.banner_timeout_s
            while (line := self._read_line(deadline, "while waiting for its banner")) is not None:
                if line.startswith("Grbl "):
                    self.banner = self._last_banner(line)
                    return self.banner
            if attempt == 0:
                self._write(SOFT_RESET, "during a soft reset")
        raise HardwareError(f"{self._name()}: no 'Grbl ...' banner within {2 * self.banner_timeout_s:g} s "
                            f"at {self.port.baudrate} baud; is it a GRBL controller, and is --baud its rate "
                            "(GRBL 1.1: 115200)?")

    def _last_banner(self, banner: str) -> str:
        deadline = time.monotonic() + BANNER_SETTLE_S
        while (line := self._read_line(deadline, "while waiting for its banner")) is not None:
            if line.startswith("Grbl "):
                banner, deadline = line, time.monotonic() + BANNER_SETTLE_S
        return banner

    def _await(self, until: Callable[[str], bool], during: str, line: ProgramLine | None,
               last: ProgramLine | None = None) -> str:
        """Poll status and read until ``until(reply)``; errors and alarms raise. ``line``: the
        line whose ``ok`` is awaited (None: the job's end, ``last`` the line sent last)."""
        homing = line is not None and line.homes
        silence_s = self.homing_timeout_s if homing else self.timeout_s
        silence_deadline = time.monotonic() + silence_s
        next_poll = time.monotonic() + self.poll_interval_s
        idle_limit = self.timeout_s + _dwell_s(line)
        idle_since: float | None = None
        stall = _Stall(self.timeout_s) if line is None else None  # the job's end: bounded as well
        sent = line or last
        where = f"line {sent.number} ({sent.text!r})" if sent else "no line"
        while True:
            now = time.monotonic()
            if now >= silence_deadline:
                raise HardwareError(f"GRBL on {self._name()} silent for {silence_s:g} s {during}" + (
                    " while homing; a longer homing cycle needs a longer --homing-timeout" if homing else ""))
            if line is not None and idle_since is not None and now - idle_since >= idle_limit:
                raise HardwareError(f"GRBL on {self._name()} stands idle but has not acknowledged {where} "
                                    f"for {idle_limit:g} s: its reply was lost; check the wiring and start again")
            if stall is not None and stall.over(now):
                raise HardwareError(f"GRBL on {self._name()} has read {stall.state!r} for {self.timeout_s:g} s "
                                    f"after {where} was acknowledged, neither moving nor ending the job (Idle); "
                                    "check the machine")
            if now >= next_poll:
                self._write(STATUS_QUERY, during)
                next_poll = now + self.poll_interval_s
            reply = self._read_line(min(next_poll, silence_deadline), during)
            if reply is None:
                continue
            silence_deadline = time.monotonic() + silence_s
            if reply.startswith("<"):
                self.last_status = reply
                idle_since = (idle_since or time.monotonic()) if reply.startswith(_STANDING) else None
                if stall is not None:
                    stall.see(reply, time.monotonic())
                self._held(reply, during)
            self._check_reply(reply, where, "the job to finish" if line is None else where)
            if until(reply):
                return reply

    def _held(self, status: str, during: str) -> None:
        """At an M0's hold: tell the operator once, then send ``~`` when ``resume`` says so. A
        status that moves on means the machine's own cycle start resumed it."""
        if self._pause is None:
            return
        if not status.startswith("<Hold:0"):
            if self._announced:
                self._pause, self._announced = None, False
            return
        if not self._announced:
            self._announced = True
            if self.on_pause is not None:
                self.on_pause(self._pause)
        if self.resume is not None and self.resume():
            self._write(CYCLE_START, during)
            self._pause, self._announced = None, False

    def _check_reply(self, reply: str, where: str, waiting_for: str) -> None:
        """Raise for a reply that ends the job: GRBL's banner again (a reset), an error, an
        alarm. ``where``: the line sent last."""
        if reply.startswith("Grbl "):
            raise HardwareError(f"GRBL on {self._name()} was reset while waiting for {waiting_for} (its "
                                "banner came again): its queue is gone and the job lost; home it and start again")
        if reply.startswith("error:"):
            code = int(reply.split(":", 1)[1]) if reply[6:].isdigit() else -1
            meaning = ERROR_MEANINGS.get(code, "see the GRBL error codes")
            raise GrblRejected(f"GRBL rejected {where}: {reply} ({meaning})", code)
        if reply.startswith("ALARM:"):
            raise HardwareError(_alarm_message(reply, where))

    def stream(self, lines: list[ProgramLine],
               progress: Callable[[int, int], None] | None = None) -> None:
        """Send every line, waiting for its ``ok``; then wait for ``Idle`` (or ``Check``, ``Sleep``)."""
        for index, line in enumerate(lines, start=1):
            self._write(line.text.encode("ascii") + b"\n", f"sending line {line.number}")
            if line.pauses:
                self._pause, self._announced = line, False
            self._await(lambda reply: reply == "ok", f"waiting for line {line.number}", line)
            self.acknowledged += 1
            if line.pauses:  # GRBL acknowledges an M0 once resumed: nothing left to prompt for
                self._pause, self._announced = None, False
            if progress is not None:
                progress(index, len(lines))
        self.last_status = ""
        self._await(lambda reply: reply.startswith(_STANDING), "waiting for the job to finish",
                    None, lines[-1] if lines else None)

    def _wait_until_stopped(self, timeout_s: float) -> bool:
        """Poll ``?`` until the status says the machine stands still; False on timeout."""
        deadline = time.monotonic() + timeout_s
        while (now := time.monotonic()) < deadline:
            self._write(STATUS_QUERY, "during a feed hold")
            poll_end = min(now + self.poll_interval_s, deadline)
            while (reply := self._read_line(poll_end, "during a feed hold")) is not None:
                if reply.startswith(_STOPPED):
                    return True
        return False

    def halt(self, hold_timeout_s: float = 3.0) -> bool:
        """Feed hold, then soft reset once stopped (see the module notes); True if the hold
        was confirmed before the reset, i.e. the position was kept."""
        self._write(FEED_HOLD, "during a feed hold")
        stopped = False
        try:
            stopped = self._wait_until_stopped(hold_timeout_s)
        finally:  # a second Ctrl-C or a lost reply still gets the queue emptied
            self._write(SOFT_RESET, "during a soft reset")
        return stopped
