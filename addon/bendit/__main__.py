"""``python -m bendit``: the command line (cli.py)."""

import signal
import sys


class _Terminated(SystemExit):
    """SIGTERM: the command ends at once, as on a second Ctrl-C, but through Python, so a file
    being written goes, its temporary file with it, and the target is left as it was."""


def _terminated(signum: int, _frame: object) -> None:
    raise _Terminated(128 + signum)


signal.signal(signal.SIGTERM, _terminated)
try:
    from .cli import main

    status = main()
except KeyboardInterrupt:  # Ctrl-C while the commands import, before main's own handler is set
    print("interrupted", file=sys.stderr)
    status = 130
except _Terminated as exc:  # said once any progress line is ended (commands end theirs on the way out)
    print("terminated", file=sys.stderr)
    status = int(exc.code)
raise SystemExit(status)
