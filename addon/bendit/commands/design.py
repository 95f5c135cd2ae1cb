"""``design SPEC -o RESULT``: the input baseline and the design stages."""

from __future__ import annotations

import argparse

from .common import add_job_arguments, load_or_report, progress_printer, write_result


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("design", help="optimise the wire for the target poses")
    add_job_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..pipeline import design_spec

    spec = load_or_report(args.spec)
    if spec is None:
        return 2
    result = design_spec(spec, progress=progress_printer(args.quiet), threads=args.threads)
    return write_result(result, args.output, args.quiet)
