"""``python -m bendit``: the command line (cli.py)."""

import signal
import sys


class _Terminated(SystemExit):
    """SIGTERM or SIGHUP (the terminal closed): the command ends at once, as on a second Ctrl-C,
    but through Python, so a file being written goes, its temporary file with it, and the target
    is left as it was, and a machine being streamed to is halted (send-gcode)."""


def _terminated(signum: int, _frame: object) -> None:
    raise _Terminated(128 + signum)


signal.signal(signal.SIGTERM, _terminated)
# Not on Windows, and not under nohup, which ignores SIGHUP so that the command runs on.
if hasattr(signal, "SIGHUP") and signal.getsignal(signal.SIGHUP) is not signal.SIG_IGN:
    signal.signal(signal.SIGHUP, _terminated)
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
