"""``ports``: list the serial ports (for ``--port``)."""

from __future__ import annotations

import argparse
import sys

from ..hardware.ports import available_ports


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("ports", help="list serial ports")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    ports = available_ports()
    if not ports:
        print("no serial ports found", file=sys.stderr)
    for port in ports:
        print(f"{port.device}\t{port.description}\t{port.hardware_id}")
    return 0
