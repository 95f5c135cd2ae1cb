"""``send-gcode PROGRAM --port PORT``: stream a G-code bend program to a GRBL bender.

The file is read as UTF-8, a byte-order mark allowed (comments may name rods in any script;
commands must be ASCII).
Ctrl-C while the port is open sends GRBL a feed hold and then a soft reset (grbl.py ``halt``)
before exiting 130, so the machine does not finish its queued moves on its own; SIGTERM and
SIGHUP (``__main__`` raises them as SystemExit) halt it the same way before exiting 128 + N.
At a program pause (``M0``, where the wire is turned by hand) the line's instruction is printed
(also with ``--quiet``: it asks for the operator's hands) and Enter on stdin sends the cycle
start ``~``; so does the machine's own button. Stdin at its end (``< /dev/null``) leaves the
button.
"""

from __future__ import annotations

import argparse
import math
import os
import select
import sys

import serial

from ..hardware.errors import HardwareError
from ..hardware.grbl import (
    HOMING_TIMEOUT_S,
    LOCKED_OUT,
    GrblRejected,
    GrblStreamer,
    ProgramLine,
    program_lines,
)
from .common import ProgressLine, positive_int


def _seconds(text: str) -> float:
    """argparse type: a finite number of seconds > 0 (NaN would never time out)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number of seconds > 0")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("send-gcode", help="stream G-code to GRBL (send-response)")
    parser.add_argument("program", help="G-code file, e.g. from `export --format gcode`")
    parser.add_argument("--port", required=True, help="serial port or pyserial URL")
    parser.add_argument("--baud", type=positive_int, default=115200, help="baud rate (default 115200)")
    parser.add_argument("--timeout", type=_seconds, default=5.0,
                        help="seconds of device silence, or of standing idle without acknowledging "
                             "a line, before giving up (default 5)")
    parser.add_argument("--homing-timeout", type=_seconds, default=HOMING_TIMEOUT_S,
                        help="seconds a $H line may take, GRBL silent meanwhile "
                             f"(default {HOMING_TIMEOUT_S:g})")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        with open(args.program, encoding="utf-8-sig") as handle:  # a byte-order mark, as editors on Windows write
            lines = program_lines(handle.read())
    except (OSError, UnicodeDecodeError) as exc:
        print(f"{args.program}: cannot read ({_reason(exc)})", file=sys.stderr)
        return 2
    except HardwareError as exc:
        print(f"{args.program}: {exc}", file=sys.stderr)
        return 2
    try:
        port = serial.serial_for_url(args.port, baudrate=args.baud, timeout=0.05,
                                     write_timeout=args.timeout)
    except (serial.SerialException, ValueError) as exc:
        print(f"{args.port}: cannot open ({exc})", file=sys.stderr)
        return 1
    progress = ProgressLine("line")
    operator = _Operator(progress)
    with port:
        streamer = GrblStreamer(port, timeout_s=args.timeout, on_pause=operator.announce,
                                resume=operator.resume, homing_timeout_s=args.homing_timeout)
        try:
            banner = streamer.connect()
            if not args.quiet:
                print(f"{args.port}: {banner}", file=sys.stderr)
            streamer.stream(lines, progress=None if args.quiet else progress)
        except GrblRejected as exc:  # the moves queued before the rejected line would run on
            progress.end()
            print(exc, file=sys.stderr)
            if exc.code == LOCKED_OUT and streamer.acknowledged == 0:  # locked from the start: nothing ran
                print(f"nothing was run: GRBL on {args.port} is locked in alarm; home it ($H) or unlock "
                      "it ($X), then send the program again", file=sys.stderr)
            else:
                _halt(streamer, args.port, "stopped")
            return 1
        except HardwareError as exc:
            progress.end()
            print(exc, file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            progress.end()
            _halt(streamer, args.port, "interrupted")
            return 130
        except SystemExit:  # SIGTERM, SIGHUP: the queued moves must not run on after we exit
            progress.end()
            _halt(streamer, args.port, "terminated")
            raise
    return 0


class _Operator:
    """The person at the bender, for program pauses: told on stderr, answering Enter on stdin.
    What was typed before a prompt does not answer it (an Enter typed ahead would have moved the
    machine while the operator's hands turn the wire)."""

    def __init__(self, progress: ProgressLine) -> None:
        self.progress = progress
        self.fd = _stdin_fd()

    def announce(self, line: ProgramLine) -> None:
        self.progress.end()
        self._pending()  # typed ahead: dropped
        what = line.note or "program pause"
        how = ("press Enter here or the machine's cycle start" if self.fd is not None
               else "press the machine's cycle start")
        print(f"line {line.number}: paused (M0): {what}; {how} to go on", file=sys.stderr, flush=True)

    def resume(self) -> bool:
        """Whether Enter came on stdin since the prompt (without waiting)."""
        return b"\n" in self._pending()

    def _pending(self) -> bytes:
        """What stdin holds now, read without waiting from its file descriptor (Python's own
        buffer would hide further lines from select); at its end stdin is given up."""
        data = b""
        try:
            while self.fd is not None and len(data) < PENDING_LIMIT and select.select([self.fd], [], [], 0)[0]:
                chunk = os.read(self.fd, 4096)
                if not chunk:
                    self.fd = None
                data += chunk
        except OSError:
            self.fd = None
        return data


PENDING_LIMIT = 1 << 16  # bytes read at once: a pipe that never ends (yes '') still returns


def _stdin_fd() -> int | None:
    """Stdin's file descriptor if it has one that select can wait on (not a test's capture)."""
    try:
        fd = sys.stdin.fileno() if sys.stdin is not None else None
        if fd is not None:
            select.select([fd], [], [], 0)
        return fd
    except (AttributeError, OSError, ValueError):
        return None


def _reason(exc: OSError | UnicodeDecodeError) -> str:
    if isinstance(exc, UnicodeDecodeError):
        return f"not UTF-8 text: byte {exc.object[exc.start]:#04x}"
    return exc.strerror or str(exc)


def _halt(streamer: GrblStreamer, port: str, why: str) -> None:
    """Stop GRBL (after Ctrl-C, SIGTERM or a rejected line) and say in what state it was left."""
    try:
        kept = streamer.halt()
    except HardwareError as exc:
        print(f"{why}; could not stop GRBL: {exc}", file=sys.stderr)
        return
    except (KeyboardInterrupt, SystemExit):  # a second signal: halt has sent the reset on its way out
        kept = False
    state = ("position kept" if kept else
             "the hold was not confirmed, so the position may be lost: home ($H) before the next job")
    print(f"{why}: sent GRBL on {port} a feed hold (!) and a soft reset (0x18); {state}",
          file=sys.stderr)
