"""``stream TRAJ.csv --port PORT --protocol maestro|ssc32``: play a servo trajectory live."""

from __future__ import annotations

import argparse
import sys

import serial

from ..hardware.errors import HardwareError
from ..hardware.maestro import MaestroLink
from ..hardware.ssc32 import Ssc32Link
from ..hardware.trajectory_player import play, player_frames
from ..servo.trajectory_csv import TrajectoryCsvError, read_trajectory_csv

DEFAULT_BAUD = {"maestro": 9600, "ssc32": 9600}  # the Maestro's USB port ignores the baud


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("stream", help="play a servo trajectory on a servo controller")
    parser.add_argument("trajectory", help="TRAJ.csv written by `servo`")
    parser.add_argument("--port", required=True, help="serial port or pyserial URL")
    parser.add_argument("--protocol", required=True, choices=sorted(DEFAULT_BAUD))
    parser.add_argument("--baud", type=int, help="baud rate (default 9600)")
    parser.add_argument("--multi-target", action="store_true",
                        help="Maestro Mini 12/18/24: one multi-target command per frame")
    parser.add_argument("--speed-us-s", type=float, default=0.0,
                        help="Maestro speed limit per channel in µs/s (default 0: unlimited)")
    parser.add_argument("--accel", type=int, default=0,
                        help="Maestro acceleration limit 0..255 (default 0: unlimited)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        frames = player_frames(read_trajectory_csv(args.trajectory))
    except (TrajectoryCsvError, HardwareError) as exc:
        print(exc, file=sys.stderr)
        return 2
    baud = args.baud or DEFAULT_BAUD[args.protocol]
    try:
        port = serial.serial_for_url(args.port, baudrate=baud, write_timeout=1.0)
    except (serial.SerialException, ValueError) as exc:
        print(f"{args.port}: cannot open ({exc})", file=sys.stderr)
        return 1
    with port:
        try:
            if args.protocol == "maestro":
                link = MaestroLink(port, multi_target=args.multi_target)
                channels = sorted({ch for frame in frames for ch in frame.targets})
                link.set_limits(channels, args.speed_us_s, args.accel)
            else:
                link = Ssc32Link(port)
            progress = None if args.quiet else _progress
            play(frames, link, progress=progress)
        except HardwareError as exc:
            print(exc, file=sys.stderr)
            return 1
    return 0


def _progress(done: int, total: int) -> None:
    print(f"\rframe {done}/{total}", end="\n" if done == total else "", file=sys.stderr)
