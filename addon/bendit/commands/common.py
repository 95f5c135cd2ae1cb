"""Shared plumbing of the commands that read a spec and write a result."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

from ..io_atomic import write_json_atomic, write_problem
from ..spec import SpecError, json_object, load_spec
from ..spec.schema import MAX_THREADS


def add_job_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", help="design spec (JSON)")
    parser.add_argument("-o", "--output", required=True, help="result file (JSON)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument("--threads", type=thread_count, default=None,
                        help="parallel poses and models (default: the spec's options.threads, else all cores)")


def add_threads_argument(parser: argparse.ArgumentParser) -> None:
    """``--threads`` on a command that does its work on one thread: spec-v1 gives every command
    the option, so a script may pass it to each."""
    parser.add_argument("--threads", type=thread_count, default=None,
                        help="accepted for a uniform command line; this command needs one thread")


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not >= 1")
    return value


def thread_count(text: str) -> int:
    """argparse type: a number of threads, 1 to MAX_THREADS (2^31 had crashed the native core)."""
    value = positive_int(text)
    if value > MAX_THREADS:
        raise argparse.ArgumentTypeError(f"{value} is more than {MAX_THREADS} threads")
    return value


def read_json(path: str) -> Any:
    """The document at ``path``, a BOM tolerated as load_spec does; its objects record repeated
    keys (bendit.spec's reader). ValueError naming the file for anything it cannot read."""
    try:
        with open(path, encoding="utf-8-sig") as handle:
            return json.loads(handle.read(), object_pairs_hook=json_object)
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.object[exc.start]:#04x})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from None
    except (ValueError, RecursionError) as exc:  # a number too long to parse; absurd nesting
        raise ValueError(f"{path}: not JSON ({exc})") from None


def load_or_report(path: str) -> dict[str, Any] | None:
    try:
        return load_spec(path)
    except SpecError as exc:
        for problem in exc.problems:
            print(problem, file=sys.stderr)
        return None


def output_problem(path: str) -> str | None:
    """What stops the result being written to ``path`` (its directory is made, as ``export``
    does), else None: checked before a long run, so that its result is not lost at the end."""
    return write_problem(path, directory_hint=" (give a file name)")


def progress_printer(quiet: bool) -> Callable[[dict[str, Any]], None] | None:
    if quiet:
        return None

    def report(p: dict[str, Any]) -> None:
        if p["stage"] == "templates":  # the similarity database, built once per wire and machine
            done, total = p["iteration"], p["total"]
            if done == total or done % max(1, total // 10) == 0:
                print(f"[templates] building the similarity database: {done}/{total} samples",
                      file=sys.stderr)
            return
        if p["stage"] == "simulate" and p["iteration"] > 0:  # equilibria, not an optimisation
            print(f"[simulate] {p['iteration']}/{p['total']} poses solved", file=sys.stderr)
            return
        if p["iteration"] == 0:  # nothing evaluated yet: no error or stress to show
            again = f" again, {p['again']}" if p.get("again") else ""  # another try of the stage
            print(f"[{p['stage']}] started{again}", file=sys.stderr)
            return
        print(f"[{p['stage']}] iteration {p['iteration']}: best objective {p['objective']:.4g}, "
              f"max error {1000 * p['error_max']:.2f} mm, stress {p['stress_ratio']:.2f}",
              file=sys.stderr)

    return report


def write_result(result: dict[str, Any], path: str, quiet: bool) -> int:
    try:
        write_json_atomic(path, result)
    except OSError as exc:
        print(f"{path}: cannot write the result ({exc.strerror or exc})", file=sys.stderr)
        return 2
    except ValueError as exc:  # a number JSON cannot hold: an overflow the checks let through
        print(f"{path}: cannot write the result ({exc})", file=sys.stderr)
        return 1
    if not quiet:
        for note in result.get("notes", []):
            print(f"note: {note}", file=sys.stderr)
        s = result["summary"]
        targeted = any(p.get("error") for p in result.get("poses", []))
        error = f"max error {1000 * s['error_max']:.2f} mm" if targeted else "no targets"
        print(f"{result['status']}: {error}, max stress ratio {s['max_stress_ratio']:.3f} -> {path}",
              file=sys.stderr)
    return 0 if result["status"] == "converged" else 1  # spec-v1: 1 on a failure to converge


@contextlib.contextmanager
def interrupt_cancels(cancel: threading.Event) -> Iterator[None]:
    """The first Ctrl-C sets ``cancel``: the job stops at its next evaluation and returns its
    best result so far (status "cancelled"), which is written; a second one ends the process at
    once (exit 130; results are written atomically, so no file is left half-written), without
    waiting for the optimiser's thread to reach its next evaluation."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(_signum: int, _frame: Any) -> None:
        if cancel.is_set():
            print("aborted: nothing written", file=sys.stderr)
            sys.stderr.flush()
            os._exit(130)
        cancel.set()
        print("cancelling: the best result so far will be written (Ctrl-C again to abort)", file=sys.stderr)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def register_job(sub: argparse._SubParsersAction, name: str, help_text: str, job_name: str,
                 cancellable: bool = False) -> None:
    """A command that reads a spec, runs ``bendit.pipeline.<job_name>`` and writes a result;
    a ``cancellable`` one writes its best result so far on Ctrl-C (exit 130)."""
    parser = sub.add_parser(name, help=help_text)
    add_job_arguments(parser)

    def run(args: argparse.Namespace) -> int:
        from .. import pipeline

        spec = load_or_report(args.spec)
        if spec is None:
            return 2
        problem = output_problem(args.output)
        if problem is not None:
            print(problem, file=sys.stderr)
            return 2
        job = getattr(pipeline, job_name)
        cancel = threading.Event()
        try:
            with interrupt_cancels(cancel) if cancellable else contextlib.nullcontext():
                result = job(spec, progress=progress_printer(args.quiet), cancel=cancel, threads=args.threads)
        except SpecError as exc:  # normalising found what validation let through: one line each
            for problem in exc.problems:
                print(problem, file=sys.stderr)
            return 2
        except ValueError as exc:  # a spec the model cannot hold that validation let through
            print(f"{args.spec}: {exc}", file=sys.stderr)
            return 2
        written = write_result(result, args.output, args.quiet)
        return 130 if result.get("status") == "cancelled" and written in (0, 1) else written

    parser.set_defaults(func=run)


class ProgressLine:
    """``<unit> k/n`` rewritten in place on stderr; ``end`` finishes it before another message
    (an error, "interrupted"), which would otherwise be glued onto it."""

    def __init__(self, unit: str) -> None:
        self.unit = unit
        self.open = False

    def __call__(self, done: int, total: int) -> None:
        print(f"\r{self.unit} {done}/{total}", end="\n" if done == total else "", file=sys.stderr)
        self.open = done != total

    def end(self) -> None:
        if self.open:
            print(file=sys.stderr)
            self.open = False
