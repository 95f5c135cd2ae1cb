"""``python -m bendit validate SPEC``: check a design spec and print its problems."""

from __future__ import annotations

import argparse
import sys

from ..spec import SpecError, load_spec
from .common import add_threads_argument

EXIT_INVALID = 2  # spec-v1.md: 2 on invalid input


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check a design spec; one problem per line on stderr",
        description="Check a design spec. Prints 'ok' and exits 0 if it is valid; otherwise "
        "prints one '<json path>: <message>' line per problem to stderr and exits 2.",
    )
    parser.add_argument("spec", metavar="SPEC", help="design spec (JSON)")
    parser.add_argument("--quiet", action="store_true", help="print nothing if the spec is valid")
    add_threads_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        load_spec(args.spec)
    except SpecError as exc:
        for problem in exc.problems:
            print(problem, file=sys.stderr)
        return EXIT_INVALID
    if not args.quiet:
        print("ok")
    return 0
