"""``export RESULT --format lra|ybc|gcode|svg|diwire -o OUT``: bend programs and drawings.

OUT is a directory (existing, or ending with a path separator) that receives one file per rod
named after it, a file of the format (``out/lamp.csv``: that file for a one-rod result, else
the prefix ``out/lamp``), or a file prefix (``out/lamp`` gives ``out/lamp_<rod>.csv``; no
``_`` is added after a prefix ending in ``_``, ``-`` or ``.``). ``ybc`` files end in ``.ybc.csv`` so
that they do not replace the ``lra`` files of the same rods. ``svg`` adds an
overview sheet of all pieces (``overview.svg`` / ``<prefix>_overview.svg``) and draws each
planar piece 1:1; ``diwire`` writes the original DIWire's binary stream. Names that clash get
a suffix (fabrication/output_files.py). Exit 2 when a piece cannot be made (the message names
the rod and the bend) or the files cannot be written (nothing is written then).
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar

from ..fabrication.errors import FabricationError
from ..fabrication.gcode import gcode_program
from ..fabrication.lra import ProgramRow, lra_csv, program_rows, ybc_csv
from ..fabrication.machine import Machine, machine_from_result
from ..fabrication.output_files import PlannedFile, plan_files, write_all_or_none
from ..fabrication.program import BendProgram, bend_program
from ..fabrication.springback import machine_springback
from ..fabrication.summary import piece_summary
from ..fabrication.svg_drawing import overview_svg, piece_svg
from ..hardware.diwire import encode_program
from ..spec.json_values import is_finite
from .common import add_threads_argument, output_problem, read_json

FORMATS = {"lra": "csv", "ybc": "ybc.csv", "gcode": "gcode", "svg": "svg", "diwire": "diwire"}
OVERVIEW = "overview"


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("export", help="bend program or 1:1 drawing per rod")
    parser.add_argument("result", help="result file (JSON) from simulate or design")
    parser.add_argument("--format", required=True, choices=sorted(FORMATS))
    parser.add_argument("-o", "--output", required=True,
                        help="directory, file of the format (one rod) or file prefix")
    parser.add_argument("--quiet", action="store_true", help="no summary on stderr")
    add_threads_argument(parser)
    parser.set_defaults(func=run)


def _load(path: str) -> dict[str, Any]:
    try:
        result = read_json(path)
    except ValueError as exc:
        raise FabricationError(str(exc)) from None
    if not isinstance(result, dict) or not isinstance(result.get("rods"), list):
        raise FabricationError("rods: the result has no list of rods")
    problems = [problem for i, rod in enumerate(result["rods"]) for problem in _rod_problems(rod, f"rods[{i}]")]
    if problems:  # one line each, as for a spec
        raise FabricationError("\n".join(problems))
    return result


def _rod_problems(rod: Any, where: str) -> list[str]:
    """What of a result's rod export reads is not of its type (the values are checked where used)."""
    if not isinstance(rod, dict):
        return [f"{where}: not an object"]
    problems = [] if isinstance(rod.get("name", ""), str) else [f"{where}.name: not a string"]
    templates = rod.get("templates", [])
    if not isinstance(templates, list):
        return [*problems, f"{where}.templates: not a list"]
    for j, template in enumerate(templates):
        if not isinstance(template, dict):
            problems.append(f"{where}.templates[{j}]: not an object")
            continue
        numbers = [key for key in ("s_start", "s_end") if key in template and not is_finite(template[key])]
        problems += [f"{where}.templates[{j}].{key}: not a number" for key in numbers]
        if not isinstance(template.get("params", {}), dict):
            problems.append(f"{where}.templates[{j}].params: not an object")
    return problems


def _render(fmt: str, program: BendProgram, rows: list[ProgramRow], machine: Machine) -> bytes:
    if fmt == "lra":
        return lra_csv(rows).encode()
    if fmt == "ybc":
        return ybc_csv(rows).encode()
    if fmt == "gcode":
        return gcode_program(program.rod, rows, machine).encode()
    if fmt == "diwire":
        return encode_program(program.rod, rows)
    return piece_svg(program, 2e3 * machine.wire_radius).encode()


Files = list[tuple[str, bytes]]  # (rod or sheet name, content)


T = TypeVar("T")


def _every(makers: list[Callable[[], T]]) -> list[T]:
    """Each maker's value, or one FabricationError listing every rod's problems (not only the
    first rod's)."""
    made, problems = [], []
    for make in makers:
        try:
            made.append(make())
        except FabricationError as exc:
            problems.append(str(exc))
    if problems:  # a machine setting's problem, found for every rod, is said once
        raise FabricationError("\n".join(dict.fromkeys(problems)))
    return made


def _render_all(args: argparse.Namespace, result: dict[str, Any]) -> tuple[Files, Files]:
    """The rods' files and the sheets (the svg overview); raises FabricationError."""
    machine = machine_from_result(result)
    springback = machine_springback(machine)
    programs = _every([functools.partial(bend_program, rod, i, machine) for i, rod in enumerate(result["rods"])])
    all_rows = _every([functools.partial(program_rows, p, springback, machine.pin_radius) for p in programs])
    drawn = [(program, rows) for program, rows in zip(programs, all_rows, strict=True)
             if args.format != "svg" or program.planar]
    contents = _every([functools.partial(_render, args.format, program, rows, machine) for program, rows in drawn])
    rods = [(program.rod, data) for (program, _), data in zip(drawn, contents, strict=True)]
    for program, rows in zip(programs, all_rows, strict=True):
        if not args.quiet:
            print(piece_summary(program.rod, rows, machine).text(), file=sys.stderr)
        _report_piece(program, args.format, args.quiet)
    sheets = []
    if args.format == "svg":
        sheets.append((OVERVIEW, overview_svg(programs, 2e3 * machine.wire_radius).encode()))
    return rods, sheets


def _write_problem(planned: list[PlannedFile]) -> str | None:
    """Why the files cannot be written, checked before any is (makes the directory)."""
    for item in planned:
        try:
            if item.path.is_dir():
                return f"{item.path}: is a directory, where this export would write a file"
        except OSError as exc:  # a name too long for the file system (a long prefix)
            return f"{item.path}: cannot write it ({exc.strerror}); this export wrote no file"
    return output_problem(str(planned[0].path)) if planned else None


def _write(planned: list[PlannedFile], contents: list[bytes], quiet: bool) -> int:
    problem = _write_problem(planned)
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    try:
        write_all_or_none([(item.path, data) for item, data in zip(planned, contents,
                                                                  strict=True)])
    except OSError as exc:
        print(f"{exc.filename}: cannot write it ({exc.strerror}); this export wrote no file",
              file=sys.stderr)
        return 2
    for item in planned:
        if item.renamed_from is not None:  # even with --quiet: the name is not the expected one
            print(f"{item.name}: {item.renamed_from.name} is taken by another file of this "
                  f"export, so this one is {item.path.name}", file=sys.stderr)
        if not quiet:
            print(f"wrote {item.path}", file=sys.stderr)
    return 0


def run(args: argparse.Namespace) -> int:
    try:
        result = _load(args.result)
        rods, sheets = _render_all(args, result)
    except FabricationError as exc:
        print(exc, file=sys.stderr)
        return 2
    if result.get("status") in ("failed", "cancelled"):  # even with --quiet: a shape not meant to be made
        print(f"status: the result is {result['status']!r}; its rest shape is exported as it is",
              file=sys.stderr)
    # The sheets keep their documented names: a rod called "overview" gets the suffix.
    planned = plan_files(args.output, [name for name, _ in rods], FORMATS[args.format],
                         reserved=[name for name, _ in sheets], rods=len(result["rods"]))
    return _write(planned, [data for _, data in sheets + rods], args.quiet)


def _report_piece(program: BendProgram, fmt: str, quiet: bool) -> None:
    if program.rounded_corners:  # even with --quiet: the piece is not the rest shape
        print(f"{program.rod}: rounded {program.rounded_corners} corners sharper than "
              "alpha_max; the piece differs from rest_points there", file=sys.stderr)
    if fmt == "svg" and not program.planar and not quiet:
        print(f"{program.rod}: spatial piece, drawn on the overview only", file=sys.stderr)
