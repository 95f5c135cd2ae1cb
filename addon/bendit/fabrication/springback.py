"""Springback compensation: a calibration table of commanded versus achieved bend angles.

The achieved angle as a function of the commanded one is the monotone piecewise-cubic Hermite
interpolant (PCHIP, Fritsch–Carlson derivatives) of the table; the command for a wanted angle
inverts it by bisection, so ``achieved(command_for(a)) == a`` to 1e-12 rad. The table must be
strictly increasing in both columns; nothing is extrapolated beyond it.

CSV format (docs/fabrication.md): lines starting with ``#`` are comments; header
``commanded_deg,achieved_deg``, or ``wire_radius_mm,commanded_deg,achieved_deg`` for a file
holding one table per wire radius (like the shipped default,
``data/springback_spring_steel.csv``).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import FabricationError
from .machine import Machine

DEFAULT_TABLE = Path(__file__).with_name("data") / "springback_spring_steel.csv"
RADIUS_MATCH = 1e-3  # mm


def _pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    h = np.diff(x)
    delta = np.diff(y) / h
    if len(x) == 2:
        return np.array([delta[0], delta[0]])
    slopes = np.zeros_like(x)
    w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
    same_sign = delta[:-1] * delta[1:] > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    slopes[1:-1] = np.where(same_sign, harmonic, 0.0)
    for end, (h0, h1, d0, d1) in ((0, (h[0], h[1], delta[0], delta[1])),
                                  (-1, (h[-1], h[-2], delta[-1], delta[-2]))):
        slope = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
        if np.sign(slope) != np.sign(d0):
            slope = 0.0
        elif np.sign(d0) != np.sign(d1) and abs(slope) > 3 * abs(d0):
            slope = 3 * d0
        slopes[end] = slope
    return slopes


class SpringbackTable:
    """Commanded → achieved bend angle (both rad), monotone, with its exact inverse."""

    def __init__(self, commanded: Sequence[float], achieved: Sequence[float]) -> None:
        self.commanded = np.asarray(commanded, dtype=float)
        self.achieved = np.asarray(achieved, dtype=float)
        if len(self.commanded) < 2 or self.commanded.shape != self.achieved.shape:
            raise FabricationError("springback table: needs at least 2 (commanded, achieved) rows")
        if np.any(np.diff(self.commanded) <= 0) or np.any(np.diff(self.achieved) <= 0):
            raise FabricationError(
                "springback table: commanded and achieved angles must both strictly increase"
            )
        self._slopes = _pchip_slopes(self.commanded, self.achieved)

    def achieved_for(self, command: float) -> float:
        """Angle (rad) the wire keeps after a commanded bend of ``command`` (rad)."""
        x, y, m = self.commanded, self.achieved, self._slopes
        if not x[0] - 1e-12 <= command <= x[-1] + 1e-12:
            raise FabricationError(
                f"springback table: command {math.degrees(command):.2f}° is outside the table "
                f"[{math.degrees(x[0]):.2f}°, {math.degrees(x[-1]):.2f}°]"
            )
        k = int(np.clip(np.searchsorted(x, command) - 1, 0, len(x) - 2))
        h = x[k + 1] - x[k]
        t = (command - x[k]) / h
        return float(
            (2 * t**3 - 3 * t**2 + 1) * y[k] + (t**3 - 2 * t**2 + t) * h * m[k]
            + (-2 * t**3 + 3 * t**2) * y[k + 1] + (t**3 - t**2) * h * m[k + 1]
        )

    def command_for(self, angle: float) -> float:
        """Command (rad) that leaves a bend of ``angle`` (rad) after springback."""
        y = self.achieved
        if not y[0] - 1e-12 <= angle <= y[-1] + 1e-12:
            raise FabricationError(
                f"springback table: a {math.degrees(angle):.2f}° bend is outside the achievable "
                f"range [{math.degrees(y[0]):.2f}°, {math.degrees(y[-1]):.2f}°]"
            )
        k = int(np.clip(np.searchsorted(y, angle) - 1, 0, len(y) - 2))
        low, high = float(self.commanded[k]), float(self.commanded[k + 1])
        for _ in range(100):
            middle = 0.5 * (low + high)
            if self.achieved_for(middle) < angle:
                low = middle
            else:
                high = middle
            if high - low < 1e-13:
                break
        return 0.5 * (low + high)


def table_from_pairs(pairs_deg: Sequence[Sequence[float]]) -> SpringbackTable:
    """Table from ``[commanded_deg, achieved_deg]`` pairs (the spec's inline form)."""
    return SpringbackTable([math.radians(p[0]) for p in pairs_deg],
                           [math.radians(p[1]) for p in pairs_deg])


def load_springback_csv(path: str | Path, wire_radius: float | None = None) -> SpringbackTable:
    """Read a calibration CSV; a multi-radius file needs ``wire_radius`` (m) to pick a table."""
    if Path(path).exists() and not Path(path).is_file():  # a device or a FIFO never ends
        raise FabricationError(f"springback table {path}: not a regular file")
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            lines = [line for line in handle if line.strip() and not line.startswith("#")]
    except OSError as exc:
        raise FabricationError(f"springback table {path}: {exc.strerror}") from None
    reader = csv.DictReader(lines)
    columns = set(reader.fieldnames or ())
    if not {"commanded_deg", "achieved_deg"} <= columns:
        raise FabricationError(
            f"springback table {path}: header needs commanded_deg,achieved_deg columns"
        )
    try:
        rows = [{key: float(value) for key, value in row.items()} for row in reader]
    except (TypeError, ValueError):
        raise FabricationError(f"springback table {path}: every cell must be a number") from None
    if "wire_radius_mm" in columns:
        if wire_radius is None:
            raise FabricationError(f"springback table {path}: holds several radii; pick one")
        wanted = wire_radius * 1e3
        rows = [row for row in rows if abs(row["wire_radius_mm"] - wanted) <= RADIUS_MATCH]
        if not rows:
            raise FabricationError(
                f"springback table {path}: no rows for wire radius {wanted:g} mm"
            )
    return table_from_pairs([[row["commanded_deg"], row["achieved_deg"]] for row in rows])


def machine_springback(machine: Machine) -> SpringbackTable | None:
    """The machine's table: its own (CSV path or pairs), else the shipped spring-steel table
    for its wire radius, else None (no radius match: command the angles as they are)."""
    table = machine.springback_table
    if isinstance(table, str):
        return load_springback_csv(table, machine.wire_radius)
    if table is not None:
        return table_from_pairs(table)
    try:
        return load_springback_csv(DEFAULT_TABLE, machine.wire_radius)
    except FabricationError:
        return None
