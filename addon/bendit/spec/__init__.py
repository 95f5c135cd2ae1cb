"""The design spec: schema, validation, defaults and loading (contract: spec-v1.md, docs/spec.md).

Dependency-free on purpose: the Blender add-on and every command validate before doing work.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

from .defaults import machine_defaults, normalize_spec
from .errors import ROOT, SpecError
from .validate import JsonObject, validate_spec

__all__ = ["SpecError", "json_object", "load_spec", "machine_defaults", "normalize_spec", "validate_spec"]


def load_spec(path: str | Path) -> dict[str, Any]:
    """Reads, validates and normalises the spec at ``path``.

    Raises SpecError for anything that makes it unusable, including an unreadable file and a
    JSON syntax error (with its line and column), so a command has one error path to handle.
    """
    try:
        text = Path(path).read_text(encoding="utf-8-sig")  # -sig: tolerate an editor's BOM
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError([f"{ROOT}: cannot read {str(path)!r}: {exc}"]) from exc
    try:
        spec = json.loads(text, object_pairs_hook=json_object)
    except json.JSONDecodeError as exc:
        raise SpecError(
            [f"{ROOT}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"]
        ) from exc
    except (ValueError, RecursionError) as exc:  # a number too long to parse; absurd nesting
        raise SpecError([f"{ROOT}: invalid JSON: {exc}"]) from exc
    return normalize_spec(spec)


def json_object(pairs: list[tuple[str, Any]]) -> JsonObject:
    """A JSON object that remembers repeated keys, which json.loads would silently collapse."""
    obj = JsonObject(pairs)
    if len(obj) < len(pairs):
        counts = Counter(key for key, _ in pairs)
        obj.duplicate_keys = tuple(key for key, count in counts.items() if count > 1)
    return obj
