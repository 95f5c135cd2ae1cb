"""The spec error type and the JSON path notation every problem message starts with.

A path reads like the Python/JS expression that reaches the value: ``rods[0].points[2]``,
``poses[1].tensions.flexor``; the document itself is ``(root)``.
"""

from __future__ import annotations

import json
import re

ROOT = "(root)"

# Keys that can be written after a dot without ambiguity; anything else is quoted.
_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*\Z")


class SpecError(Exception):
    """A design spec that cannot be used; ``problems`` holds one ``"<path>: <message>"`` each."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))

    def __str__(self) -> str:
        return "\n".join(self.problems)


def key_path(parent: str, key: object) -> str:
    """Path of member ``key`` of the object at ``parent``."""
    text = key if isinstance(key, str) and _PLAIN_KEY.match(key) else None
    if text is None:
        return f"{_prefix(parent)}[{json.dumps(str(key))}]"
    return f"{parent}.{text}" if parent != ROOT else text


def index_path(parent: str, index: int) -> str:
    """Path of element ``index`` of the array at ``parent``."""
    return f"{_prefix(parent)}[{index}]"


def _prefix(parent: str) -> str:
    return "" if parent == ROOT else parent
