"""``python -m bendit``: the command line (cli.py)."""

import signal
import sys


def _terminated(signum: int, _frame: object) -> None:
    """SIGTERM ends the command at once, as a second Ctrl-C does, but through Python: a file
    being written goes, its temporary file with it, and the target is left as it was."""
    print("terminated", file=sys.stderr)
    raise SystemExit(128 + signum)


signal.signal(signal.SIGTERM, _terminated)
try:
    from .cli import main

    status = main()
except KeyboardInterrupt:  # Ctrl-C while the commands import, before main's own handler is set
    print("interrupted", file=sys.stderr)
    status = 130
raise SystemExit(status)
