"""Command line: ``python -m bendit COMMAND ...`` (contract: docs/spec-v1.md).

Each command lives in ``bendit.commands.<name>`` and exposes ``register(subparsers)``,
which adds its parser and sets ``func(args) -> int`` as the handler.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

COMMANDS = ("simulate", "design", "validate", "export", "servo", "stream", "send_gcode",
            "templates", "ports")
# Packages only some commands need, by module: without one those commands say so and the others
# still run (Blender's exports call main() in a Python that may lack pyserial).
OPTIONAL = {"serial": "pyserial"}


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    from .commands.common import thread_count

    parser = argparse.ArgumentParser(prog="python -m bendit", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version",
                        version=f"bendit {__version__} (spec v1: bendit_spec and bendit_result 1)")
    # Also before the command (spec-v1 gives every command both): the command's own take precedence.
    parser.add_argument("--quiet", action="store_true", dest="quiet_before", help="no progress on stderr")
    parser.add_argument("--threads", type=thread_count, default=None, dest="threads_before",
                        help="parallel poses and models")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        try:
            # Relative: installed as a Blender extension the package is bl_ext.<repo>.bendit.
            module = importlib.import_module(f".commands.{name}", __package__)
        except ModuleNotFoundError as exc:
            if exc.name == f"{__package__}.commands.{name}":
                continue
            missing = (exc.name or "").split(".")[0]
            if missing not in OPTIONAL:
                raise
            _unavailable(sub, name.replace("_", "-"), OPTIONAL[missing])
            continue
        module.register(sub)
    return parser


def _unavailable(sub: argparse._SubParsersAction, command: str, package: str) -> None:
    """A command whose module needs a package that is not installed: it says which."""
    parser = sub.add_parser(command, help=f"(needs the Python package {package})", add_help=False)
    parser.add_argument("rest", nargs=argparse.REMAINDER)

    def run(_args: argparse.Namespace) -> int:
        print(f"python -m bendit {command}: needs the Python package {package} "
              f"(pip install {package})", file=sys.stderr)
        return 1

    parser.set_defaults(func=run)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.quiet_before and hasattr(args, "quiet"):
        args.quiet = True
    if args.threads_before is not None and getattr(args, "threads", 0) is None:
        args.threads = args.threads_before
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (``templates info | head``): nothing left to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no error as Python flushes
        return 141
