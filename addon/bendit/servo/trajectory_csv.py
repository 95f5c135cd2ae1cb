"""The servo trajectory CSV of spec-v1: ``frame,time_s,cable,tension_n,length_m,pulse_us``,
one row per frame and cable, followed by the added columns ``channel,min_us,max_us,flags``
(flags joined with ``|``; see mapping.py). The reader accepts files with or without the added
columns but insists on the six spec columns first, in order."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from .mapping import ServoSample

HEADER = ("frame", "time_s", "cable", "tension_n", "length_m", "pulse_us")
EXTRA = ("channel", "min_us", "max_us", "flags")


class TrajectoryCsvError(ValueError):
    """A trajectory file that cannot be read; the message names the file and the line."""


def trajectory_csv_text(samples: list[ServoSample]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(HEADER + EXTRA)
    for s in samples:
        writer.writerow([
            s.frame, f"{s.time_s:.6f}", s.cable, f"{s.tension_n:.6g}", f"{s.length_m:.9f}",
            f"{s.pulse_us:.2f}", "" if s.channel is None else s.channel,
            "" if s.min_us is None else f"{s.min_us:g}",
            "" if s.max_us is None else f"{s.max_us:g}",
            "|".join(s.flags),
        ])
    return buffer.getvalue()


def _optional(row: dict[str, str], key: str) -> str | None:
    value = row.get(key)
    return value if value not in (None, "") else None


def read_trajectory_csv(path: str | Path) -> list[ServoSample]:
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            if tuple(reader.fieldnames or ())[: len(HEADER)] != HEADER:
                raise TrajectoryCsvError(f"{path}: header must start with {','.join(HEADER)}")
            rows = list(reader)
    except OSError as exc:
        raise TrajectoryCsvError(f"{path}: {exc.strerror}") from None
    samples = []
    for line, row in enumerate(rows, start=2):
        try:
            channel, low, high = (_optional(row, k) for k in ("channel", "min_us", "max_us"))
            samples.append(ServoSample(
                frame=int(row["frame"]), time_s=float(row["time_s"]), cable=row["cable"],
                tension_n=float(row["tension_n"]), length_m=float(row["length_m"]),
                pulse_us=float(row["pulse_us"]),
                channel=None if channel is None else int(channel),
                min_us=None if low is None else float(low),
                max_us=None if high is None else float(high),
                flags=tuple(f for f in (row.get("flags") or "").split("|") if f),
            ))
        except (TypeError, ValueError):
            raise TrajectoryCsvError(f"{path}: line {line}: not a valid trajectory row") from None
    return samples
