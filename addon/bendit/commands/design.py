"""``design SPEC -o RESULT``: the input baseline and the design stages; Ctrl-C writes the best
result so far (status "cancelled") and exits 130."""

from __future__ import annotations

import argparse

from .common import register_job


def register(sub: argparse._SubParsersAction) -> None:
    register_job(sub, "design", "optimise the wire for the target poses", "design_spec", cancellable=True)
