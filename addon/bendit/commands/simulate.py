"""``simulate SPEC -o RESULT``: equilibrium of the given rest shape in every pose."""

from __future__ import annotations

import argparse

from .common import register_job


def register(sub: argparse._SubParsersAction) -> None:
    register_job(sub, "simulate", "solve every pose of the given rest shape", "simulate_spec")
