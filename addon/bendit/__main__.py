"""``python -m bendit``: the command line (cli.py)."""

import sys

try:
    from .cli import main

    status = main()
except KeyboardInterrupt:  # Ctrl-C while the commands import, before main's own handler is set
    print("interrupted", file=sys.stderr)
    status = 130
raise SystemExit(status)
