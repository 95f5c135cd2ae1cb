"""``export RESULT --format lra|ybc|gcode|svg|diwire -o OUT``: bend programs and drawings.

OUT is a directory (existing, or ending with a path separator) that receives one file per rod
named after it, or a file prefix (``out/lamp`` gives ``out/lamp_<rod>.csv``; no ``_`` is
added after a prefix ending in ``_``, ``-`` or ``.``). ``svg`` adds an
overview sheet of all pieces (``overview.svg`` / ``<prefix>_overview.svg``) and draws each
planar piece 1:1; ``diwire`` writes the original DIWire's binary stream. Exit 2 when a piece
cannot be made (the message names the rod and the bend).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from pathlib import Path
from typing import Any

from ..fabrication.errors import FabricationError
from ..fabrication.gcode import gcode_program
from ..fabrication.lra import ProgramRow, lra_csv, program_rows, ybc_csv
from ..fabrication.machine import Machine, machine_from_result
from ..fabrication.program import BendProgram, bend_program
from ..fabrication.springback import machine_springback
from ..fabrication.summary import piece_summary
from ..fabrication.svg_drawing import overview_svg, piece_svg
from ..hardware.diwire import encode_program
from ..io_atomic import write_bytes_atomic

FORMATS = {"lra": "csv", "ybc": "csv", "gcode": "gcode", "svg": "svg", "diwire": "diwire"}


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("export", help="bend program or 1:1 drawing per rod")
    parser.add_argument("result", help="result file (JSON) from simulate or design")
    parser.add_argument("--format", required=True, choices=sorted(FORMATS))
    parser.add_argument("-o", "--output", required=True, help="directory or file prefix")
    parser.add_argument("--quiet", action="store_true", help="no summary on stderr")
    parser.set_defaults(func=run)


def output_path(output: str, name: str, extension: str) -> Path:
    """Where the file for ``name`` goes, OUT being a directory or a prefix."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", name)
    if output.endswith(("/", os.sep)) or Path(output).is_dir():
        Path(output).mkdir(parents=True, exist_ok=True)
        return Path(output) / f"{safe}.{extension}"
    separator = "" if output.endswith(("_", "-", ".")) else "_"
    return Path(f"{output}{separator}{safe}.{extension}")


def _load(path: str) -> dict[str, Any]:
    try:
        with open(path, encoding="utf-8") as handle:
            result = json.load(handle)
    except OSError as exc:
        raise FabricationError(f"{path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise FabricationError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(result, dict) or not isinstance(result.get("rods"), list):
        raise FabricationError("rods: the result has no list of rods")
    return result


def _render(fmt: str, program: BendProgram, rows: list[ProgramRow], machine: Machine) -> bytes:
    if fmt == "lra":
        return lra_csv(rows).encode()
    if fmt == "ybc":
        return ybc_csv(rows).encode()
    if fmt == "gcode":
        return gcode_program(program.rod, rows, machine).encode()
    if fmt == "diwire":
        return encode_program(rows)
    return piece_svg(program, 2e3 * machine.wire_radius).encode()


def run(args: argparse.Namespace) -> int:
    try:
        result = _load(args.result)
        machine = machine_from_result(result)
        springback = machine_springback(machine)
        programs = [bend_program(rod, i, machine) for i, rod in enumerate(result["rods"])]
        files = []
        for program in programs:
            rows = program_rows(program, springback, machine.pin_radius)
            if args.format != "svg" or program.planar:
                path = output_path(args.output, program.rod, FORMATS[args.format])
                files.append((path, _render(args.format, program, rows, machine)))
            if not args.quiet:
                print(piece_summary(program.rod, rows, machine).text(), file=sys.stderr)
                _report_piece(program, args.format)
    except FabricationError as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.format == "svg":
        sheet = overview_svg(programs, 2e3 * machine.wire_radius)
        files.append((output_path(args.output, "overview", "svg"), sheet.encode()))
    for path, data in files:
        Path(path).parent.mkdir(parents=True, exist_ok=True)  # "-o out/finger" makes out/
        write_bytes_atomic(path, data)
        if not args.quiet:
            print(f"wrote {path}", file=sys.stderr)
    return 0


def _report_piece(program: BendProgram, fmt: str) -> None:
    if program.rounded_corners:
        print(f"{program.rod}: rounded {program.rounded_corners} corners sharper than "
              "alpha_max; the piece differs from rest_points there", file=sys.stderr)
    if fmt == "svg" and not program.planar:
        print(f"{program.rod}: spatial piece, drawn on the overview only", file=sys.stderr)
