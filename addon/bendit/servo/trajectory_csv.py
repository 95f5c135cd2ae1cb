"""The servo trajectory CSV of spec-v1: ``frame,time_s,cable,tension_n,length_m,pulse_us``,
one row per frame and cable, followed by the added columns ``channel,min_us,max_us,flags``
(flags joined with ``|``; see mapping.py). A cable without a servo has pulse_us, channel, min_us
and max_us empty. The reader is for playing a trajectory: it accepts files with or without the
added columns but insists on the six spec columns first, in order, on UTF-8 text, on finite
numbers (a NaN pulse would pass every clamp) and on a pulse in every row (a cable without one
cannot be played); a bad field is named by line and column."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from ..spec.errors import key_path
from .mapping import ServoSample

HEADER = ("frame", "time_s", "cable", "tension_n", "length_m", "pulse_us")
EXTRA = ("channel", "min_us", "max_us", "flags")
T = TypeVar("T")


class TrajectoryCsvError(ValueError):
    """A trajectory file that cannot be read; the message names the file and the line."""


def trajectory_csv_text(samples: list[ServoSample]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(HEADER + EXTRA)
    for s in samples:
        writer.writerow([
            s.frame, f"{s.time_s:.6f}", s.cable, f"{s.tension_n:.6g}", f"{s.length_m:.9f}",
            "" if s.pulse_us is None else f"{s.pulse_us:.2f}",
            "" if s.channel is None else s.channel,
            "" if s.min_us is None else f"{s.min_us:g}",
            "" if s.max_us is None else f"{s.max_us:g}",
            "|".join(s.flags),
        ])
    return buffer.getvalue()


class _BadField(ValueError):
    """A field that is not what its column needs; the message names the column."""


def _integer(row: dict[str, str], key: str) -> int:
    try:
        return int(row[key])
    except (TypeError, ValueError):
        raise _BadField(f"{key}: {row.get(key)!r} is not an integer") from None


def _finite(row: dict[str, str], key: str) -> float:
    """A float column; NaN and infinity are refused (a NaN pulse cannot be clamped or sent)."""
    try:
        value = float(row[key])
    except (TypeError, ValueError):
        raise _BadField(f"{key}: {row.get(key)!r} is not a number") from None
    if not math.isfinite(value):
        raise _BadField(f"{key}: {row[key]!r} is not a finite number")
    return value


def _optional(row: dict[str, str], key: str, parse: Callable[[dict[str, str], str], T]) -> T | None:
    return None if row.get(key) in (None, "") else parse(row, key)


def _sample(row: dict[str, str]) -> ServoSample:
    if row.get("cable") is None:
        raise _BadField("the row has fewer columns than the header")
    if row["pulse_us"] == "":  # what `servo` writes for a cable without a servo
        raise _BadField(f"cable {row['cable']!r} has no pulse_us: the spec gives it no servo "
                        f"(add {key_path('servos', row['cable'])} and run servo again)")
    return ServoSample(
        frame=_integer(row, "frame"), time_s=_finite(row, "time_s"), cable=row["cable"],
        tension_n=_finite(row, "tension_n"), length_m=_finite(row, "length_m"),
        pulse_us=_finite(row, "pulse_us"), channel=_optional(row, "channel", _integer),
        min_us=_optional(row, "min_us", _finite), max_us=_optional(row, "max_us", _finite),
        flags=tuple(f for f in (row.get("flags") or "").split("|") if f),
    )


def trajectory_rows(path: str | Path) -> list[dict[str, str]]:
    """The file's rows as header -> text, its header checked (TrajectoryCsvError)."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:  # a spreadsheet's BOM too
            reader = csv.DictReader(handle)
            if tuple(reader.fieldnames or ())[: len(HEADER)] != HEADER:
                raise TrajectoryCsvError(f"{path}: header must start with {','.join(HEADER)}")
            return list(reader)
    except OSError as exc:
        raise TrajectoryCsvError(f"{path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        bad = exc.object[exc.start]
        raise TrajectoryCsvError(f"{path}: not UTF-8 text (byte {bad:#04x}); is it a trajectory "
                                 "CSV?") from None
    except csv.Error as exc:
        raise TrajectoryCsvError(f"{path}: not a CSV file ({exc})") from None


def read_trajectory_csv(path: str | Path) -> list[ServoSample]:
    samples = []
    for line, row in enumerate(trajectory_rows(path), start=2):
        try:
            samples.append(_sample(row))
        except _BadField as exc:
            raise TrajectoryCsvError(f"{path}: line {line}: {exc}") from None
    return samples
