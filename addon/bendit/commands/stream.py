"""``stream TRAJ.csv --port PORT --protocol maestro|ssc32``: play a servo trajectory live.

Everything is checked before the port is opened: the file (exit 2, naming the line and
column, the cable without a pulse because the spec gave it no servo, or a file without rows),
every row and move against the controller's range (exit 2, naming the frame and cable), and the
link's byte rate against the frame rate (SSC-32: exit 2 with a hint to raise --baud; Maestro: a
warning, since its USB command port is not limited by the baud rate). A Maestro's error register is read
before the stream (errors left from before are said and cleared), every half second during it
where a frame's wait leaves room, and after it: an error sent the servos home, so the stream
stops and exits 1 naming it. An SSC-32 is asked ``Q`` first: one that does not answer is
streamed to with a note (its TX may not be wired back).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import serial

from ..hardware import maestro, ssc32
from ..hardware.errors import HardwareError
from ..hardware.limits import ControllerLimits
from ..hardware.maestro import MaestroLink
from ..hardware.ssc32 import Ssc32Link
from ..hardware.trajectory_player import (
    PlayerFrame,
    link_problem,
    play,
    playback_problem,
    player_frames,
)
from ..servo.trajectory_csv import TrajectoryCsvError, read_trajectory_csv
from .common import ProgressLine, positive_int

DEFAULT_BAUD = {"maestro": 9600, "ssc32": 9600}  # the Maestro's USB port ignores the baud
LIMITS: dict[str, ControllerLimits] = {"maestro": maestro.LIMITS, "ssc32": ssc32.LIMITS}


def _acceleration(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= maestro.MAX_ACCELERATION:
        raise argparse.ArgumentTypeError(
            f"{text!r}: must be a whole number 0..{maestro.MAX_ACCELERATION} (0: unlimited)")
    return value


def _speed(text: str) -> float:
    try:
        maestro.speed_units(value := float(text))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: must be 0 (unlimited) to {maestro.MAX_SPEED_US_S:g} us/s") from None
    return value


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("stream", help="play a servo trajectory on a servo controller")
    parser.add_argument("trajectory", help="TRAJ.csv written by `servo`")
    parser.add_argument("--port", required=True, help="serial port or pyserial URL")
    parser.add_argument("--protocol", required=True, choices=sorted(DEFAULT_BAUD))
    parser.add_argument("--baud", type=positive_int, help="baud rate (default 9600)")
    parser.add_argument("--multi-target", action="store_true",
                        help="Maestro Mini 12/18/24: one multi-target command per frame")
    parser.add_argument("--speed-us-s", type=_speed, default=0.0,
                        help="Maestro speed limit per channel in µs/s, in steps of 25 (a "
                             "smaller non-zero limit becomes 25); default 0: unlimited")
    parser.add_argument("--accel", type=_acceleration, default=0,
                        help="Maestro acceleration limit 0..255 (default 0: unlimited)")
    parser.add_argument("--detect-baud", action="store_true",
                        help="Maestro on its RX line in 'UART, detect baud rate' mode: send "
                             "the baud indication 0xAA first")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.set_defaults(func=run)


def _encoder(args: argparse.Namespace) -> Callable[[PlayerFrame, float], bytes]:
    if args.protocol == "maestro":
        return lambda frame, _duration: maestro.frame_message(frame.targets, args.multi_target)
    return lambda frame, duration: ssc32.frame_command(frame.targets, duration)


def _checked_frames(args: argparse.Namespace, baud: int) -> list[PlayerFrame] | None:
    """The frames to play, or None after saying on stderr why they cannot be played."""
    try:
        samples = read_trajectory_csv(args.trajectory)
        frames = player_frames(samples)
    except (TrajectoryCsvError, HardwareError) as exc:
        print(exc, file=sys.stderr)
        return None
    if not frames:  # a header alone had streamed nothing and exited 0
        print(f"{args.trajectory}: no frames to play (the file has no rows after its header)", file=sys.stderr)
        return None
    problem = playback_problem(samples, frames, LIMITS[args.protocol])
    if problem is not None:
        print(f"{args.trajectory}: {problem}", file=sys.stderr)
        return None
    slow = link_problem(frames, _encoder(args), baud)
    if slow is not None and args.protocol == "ssc32":
        print(f"{args.trajectory}: {slow}; raise --baud (the SSC-32 also runs at 38400 or "
              "115200, chosen with its button)", file=sys.stderr)
        return None
    if slow is not None and not args.quiet:
        print(f"warning: {slow}; frames will fall behind unless this is the Maestro's USB "
              "command port, which ignores the baud rate", file=sys.stderr)
    return frames


def _note_speed_rounding(args: argparse.Namespace) -> None:
    units = maestro.speed_units(args.speed_us_s)
    used = units * maestro.US_PER_S_PER_SPEED_UNIT
    if args.protocol == "maestro" and used != args.speed_us_s and not args.quiet:
        print(f"note: --speed-us-s {args.speed_us_s:g} is sent as {units} Maestro speed "
              f"unit{'s' * (units != 1)} ({used:g} us/s)", file=sys.stderr)


def _play(args: argparse.Namespace, port: serial.Serial, frames: list[PlayerFrame],
          progress: ProgressLine | None) -> int:
    """Stream the frames; the number skipped after the host fell behind."""
    if args.protocol == "ssc32":
        link = Ssc32Link(port)
        if not link.answers():
            print(f"note: the SSC-32 on {args.port} did not answer Q (its TX not wired back, or --baud not "
                  "its rate: 9600, 38400 or 115200 by its button?); streaming to it anyway", file=sys.stderr)
        return play(frames, link, progress=progress)
    link = MaestroLink(port, multi_target=args.multi_target)
    before = link.detect_baud() if args.detect_baud else link.read_errors()
    answers = _said_and_cleared(before, args.port)
    channels = sorted({ch for frame in frames for ch in frame.targets})
    link.set_limits(channels, args.speed_us_s, args.accel)

    def check() -> None:
        errors = link.read_errors()
        if errors:  # each sent the servos home: the motion is no longer what is streamed
            raise HardwareError(f"Maestro on {args.port}: {', '.join(maestro.error_names(errors))} during the "
                                "stream; on each error the Maestro sent its servos to their home positions")

    skipped = play(frames, link, progress=progress, check=check if answers else None)
    if answers:
        check()
    return skipped


def _said_and_cleared(errors: int | None, port: str) -> bool:
    """Say the errors from before this stream (reading them cleared them); whether the Maestro
    answered at all. The notes are printed even with --quiet: they are about the hardware."""
    if errors is None:
        print(f"note: the Maestro on {port} did not answer Get Errors (its TX not connected?): errors "
              "during the stream cannot be reported", file=sys.stderr)
        return False
    if errors:
        print(f"note: the Maestro on {port} had {', '.join(maestro.error_names(errors))} from before this "
              "stream (now cleared)", file=sys.stderr)
    return True


MAESTRO_OPTIONS = ("multi_target", "speed_us_s", "accel", "detect_baud")


def _misplaced_option(args: argparse.Namespace) -> str | None:
    """A Maestro option given for another protocol: it would be ignored without a word."""
    if args.protocol == "maestro":
        return None
    given = [name for name in MAESTRO_OPTIONS if getattr(args, name)]
    if not given:
        return None
    return f"--{given[0].replace('_', '-')} is a Maestro option; --protocol {args.protocol} has none of it"


def run(args: argparse.Namespace) -> int:
    if (misplaced := _misplaced_option(args)) is not None:
        print(misplaced, file=sys.stderr)
        return 2
    baud = args.baud or DEFAULT_BAUD[args.protocol]
    frames = _checked_frames(args, baud)
    if frames is None:
        return 2
    _note_speed_rounding(args)
    try:
        port = serial.serial_for_url(args.port, baudrate=baud, write_timeout=1.0)
    except (serial.SerialException, ValueError) as exc:
        print(f"{args.port}: cannot open ({exc})", file=sys.stderr)
        return 1
    progress = ProgressLine("frame")
    with port:
        try:
            skipped = _play(args, port, frames, None if args.quiet else progress)
        except HardwareError as exc:
            progress.end()
            print(exc, file=sys.stderr)
            return 1
        except (KeyboardInterrupt, SystemExit):  # Ctrl-C, SIGTERM, SIGHUP: the servos stay where they are
            progress.end()  # "interrupted" or "terminated" comes on a line of its own; the port closes
            raise
    if skipped:
        print(f"warning: {skipped} of {len(frames)} frames were skipped: the host fell behind, and when "
              "each one's turn came the next was already due", file=sys.stderr)
    return 0
