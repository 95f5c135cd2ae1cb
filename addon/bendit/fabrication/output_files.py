"""The files of one export: their names, and writing all of them or none.

Names: OUT is a directory (it exists, or ends with a path separator), a file of the format
(``out/lamp.csv``: that file for a one-rod result, else the prefix ``out/lamp``) or a file
prefix (``out/lamp`` gives ``out/lamp_<name>.<ext>``; no ``_`` after a prefix ending in ``_``,
``-`` or ``.``). A name keeps ``A-Za-z0-9_.-`` and turns anything else into ``_``, so different rods
can map to the same file (``leg 1`` and ``leg/1``). Such a clash is resolved in file order, so
the same result always gives the same names: a reserved name (the overview sheet) keeps its
own, and each later clash gets the first free suffix ``_2``, ``_3``, … Names are compared
without case, as on the file systems of macOS and Windows. A name's part of the file name is
cut to 150 characters, the cut ending in 8 hex digits of the whole name's digest (file systems
allow 255 bytes, and the temporary file beside the target adds 15).

Writing: every file first goes to a temporary file beside its target (flushed and fsynced);
only when all of them are written are they renamed over their targets. A failing rename puts
back the files renamed before it (the old file, from a hard link made just before, or no file
if there was none), so an export leaves all its files or none of them.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import stat
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..io_atomic import fsync_directory, temporary_beside, write_temporary

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")
_LONGEST_NAME = 150  # characters of a rod's name kept in its file name (all ASCII by then)


def _safe_name(name: str) -> str:
    safe = _UNSAFE.sub("_", name)
    if len(safe) <= _LONGEST_NAME:
        return safe
    digest = hashlib.sha256(name.encode()).hexdigest()[:8]
    return f"{safe[:_LONGEST_NAME - 9]}_{digest}"


@dataclass(frozen=True)
class PlannedFile:
    name: str  # what the file is for: a rod's name, or "overview"
    path: Path
    renamed_from: Path | None = None  # the path the name would have had without a clash


def _named_file(output: str, extension: str) -> bool:
    """Whether OUT names a file of this format (``out/lamp.csv``) rather than a prefix."""
    return (not output.endswith(("/", os.sep)) and not _is_dir(Path(output))
            and Path(output).name.casefold().endswith(f".{extension}".casefold())
            and len(Path(output).name) > len(extension) + 1)


def _location(output: str, extension: str) -> tuple[Path, str]:
    """The directory the files go to, and the prefix of their names (a named file's stem)."""
    if output.endswith(("/", os.sep)) or _is_dir(Path(output)):
        return Path(output), ""
    if _named_file(output, extension):
        output = output[:-len(extension) - 1]
    base = Path(output)
    separator = "" if output.endswith(("_", "-", ".")) else "_"
    return base.parent, f"{base.name}{separator}"


def _is_dir(path: Path) -> bool:
    """False also where the path cannot be looked at (a name too long): writing reports it."""
    try:
        return path.is_dir()
    except OSError:
        return False


def _free_stem(stem: str, extension: str, taken: set[str]) -> str:
    candidate, count = stem, 1
    while f"{candidate}.{extension}".casefold() in taken:
        count += 1
        candidate = f"{stem}_{count}"
    return candidate


def plan_files(output: str, names: Sequence[str], extension: str,
               reserved: Sequence[str] = (), rods: int | None = None) -> list[PlannedFile]:
    """Distinct paths for ``reserved`` names first (they keep theirs), then ``names`` in order;
    returned in that order too. OUT naming a file of the format (``lamp.csv``) is that file
    for a result of one rod, else the prefix ``lamp``. ``rods``: the result's number of rods
    where not every one has a file (svg draws no spatial piece); by default one per name."""
    one_rod = (len(names) if rods is None else rods) == 1 and len(names) == 1
    directory, prefix = _location(output, extension)
    own = Path(output).name[:-len(extension) - 1] if _named_file(output, extension) and one_rod else None
    taken: set[str] = set()
    planned = []
    for i, name in enumerate([*reserved, *names]):
        stem = own if own is not None and i == len(reserved) else prefix + _safe_name(name)
        free = _free_stem(stem, extension, taken)
        taken.add(f"{free}.{extension}".casefold())
        clash = directory / f"{stem}.{extension}" if free != stem else None
        planned.append(PlannedFile(name, directory / f"{free}.{extension}", clash))
    return planned


def _remove(paths: Sequence[Path | None]) -> None:
    for path in paths:
        if path is not None:
            with contextlib.suppress(OSError):
                path.unlink()


@dataclass
class _Placed:
    target: Path
    existed: bool
    backup: Path | None  # a hard link to the old file, to put it back


def _backup(target: Path) -> Path | None:
    """A hard link to the file at ``target``, or None (no file, or no hard links here)."""
    if not target.exists():
        return None
    backup = temporary_beside(target, "bak")
    try:
        os.link(target, backup)
    except OSError:
        return None
    return backup


def _undo(placed: Sequence[_Placed]) -> None:
    for item in reversed(placed):
        with contextlib.suppress(OSError):
            if item.backup is not None:
                os.replace(item.backup, item.target)
            elif not item.existed:
                item.target.unlink()


def _place(temp: Path, target: Path) -> _Placed:
    existed = target.exists()
    backup = _backup(target)
    try:
        if existed:
            os.chmod(temp, stat.S_IMODE(target.stat().st_mode))
        os.replace(temp, target)
    except BaseException:
        _remove([backup])
        raise
    return _Placed(target, existed, backup)


def _naming(target: Path, exc: OSError) -> OSError:
    """The error with the target's name rather than the temporary file's."""
    return OSError(exc.errno, exc.strerror or str(exc), str(target))


def write_all_or_none(files: Sequence[tuple[Path, bytes]]) -> None:
    """Write every file, or leave every target as it was and raise an OSError naming the
    target that failed."""
    temps: list[Path] = []
    try:
        for target, data in files:
            try:
                temps.append(write_temporary(target, data))
            except OSError as exc:
                raise _naming(target, exc) from exc
    except BaseException:
        _remove(temps)
        raise
    placed: list[_Placed] = []
    try:
        for temp, (target, _data) in zip(temps, files, strict=True):
            try:
                placed.append(_place(temp, target))
            except OSError as exc:
                raise _naming(target, exc) from exc
    except BaseException:
        _remove(temps[len(placed):])
        _undo(placed)
        raise
    _remove([item.backup for item in placed])
    for directory in {target.parent for target, _data in files}:
        fsync_directory(directory)
