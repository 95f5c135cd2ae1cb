"""Atomic file writes: readers see the old file or the new one, never a half-written one.

Each write goes to a temporary file in the target's directory (so the final rename stays on one
file system), is flushed and fsynced, then renamed over the target with os.replace. On any
failure the temporary file is removed and the old file is left as it was.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import stat
from pathlib import Path
from typing import Any

from .spec.errors import ROOT, index_path, key_path


def write_json_atomic(path: str | Path, obj: Any, *, indent: int | None = 2) -> None:
    """Writes ``obj`` as JSON. Raises ValueError naming the key path of any NaN or infinity."""
    bad = _non_finite_path(obj, ROOT)
    if bad is not None:
        raise ValueError(f"{bad}: cannot write a non-finite number to JSON")
    # The walk gives the helpful message; allow_nan=False is the guarantee behind it.
    text = json.dumps(obj, indent=indent, allow_nan=False, ensure_ascii=False) + "\n"
    write_text_atomic(path, text)


def write_text_atomic(path: str | Path, text: str, *, encoding: str = "utf-8") -> None:
    """Writes ``text`` as is (no newline translation, so files match across platforms)."""
    write_bytes_atomic(path, text.encode(encoding))


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    target = Path(path)
    if _special(target):  # /dev/null, a FIFO: written through, as a shell's > does; never replaced
        with open(target, "wb") as handle:
            handle.write(data)
            handle.flush()
        return
    temp = write_temporary(target, data)
    try:
        if target.exists():
            os.chmod(temp, stat.S_IMODE(target.stat().st_mode))
        os.replace(temp, target)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
    fsync_directory(target.parent)


def _special(target: Path) -> bool:
    """A device, FIFO or socket (through a symlink too): a rename would put a plain file in its
    place (as root, -o /dev/null would have replaced the system's)."""
    try:
        mode = target.stat().st_mode
    except OSError:
        return False
    return stat.S_ISCHR(mode) or stat.S_ISBLK(mode) or stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode)


def temporary_beside(target: Path, kind: str = "tmp") -> Path:
    """A hidden name next to ``target`` that no other writer picks."""
    return target.with_name(f".{target.name}.{secrets.token_hex(4)}.{kind}")


def write_temporary(target: Path, data: bytes) -> Path:
    """``data`` written and synced to a new temporary file next to ``target``; its path."""
    temp = temporary_beside(target)
    # O_EXCL: never write into someone else's file; mode 0o666 lets the umask apply, as for
    # an ordinary new file (mkstemp would make it 0o600).
    fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
    return temp


def fsync_directory(directory: Path) -> None:
    """Makes renames into ``directory`` durable; not possible (nor needed) on Windows."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):
            os.fsync(fd)
    finally:
        os.close(fd)


def _non_finite_path(value: Any, path: str) -> str | None:
    if isinstance(value, float):
        return None if math.isfinite(value) else path
    if isinstance(value, dict):
        items = ((key_path(path, key), item) for key, item in value.items())
    elif isinstance(value, list | tuple):
        items = ((index_path(path, i), item) for i, item in enumerate(value))
    else:
        return None
    for item_path, item in items:
        found = _non_finite_path(item, item_path)
        if found is not None:
            return found
    return None


def write_problem(path: str | Path, directory_hint: str = "") -> str | None:
    """Make ``path``'s directory and say what stops a file being written there, else None:
    asked before a long run or build, so that its work is not lost at the end. ``directory_hint``
    follows the message where ``path`` is a directory."""
    target = Path(path)
    if target.is_dir():
        return f"{path}: is a directory{directory_hint}"
    blocking = next((p for p in target.parents if p.exists()), None)
    if blocking is not None and not blocking.is_dir():
        return f"{path}: {blocking} is a file, not a directory"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"{path}: cannot make its directory ({exc.strerror or exc})"
    if not os.access(target.parent, os.W_OK):
        return f"{path}: its directory is not writable"
    return None
