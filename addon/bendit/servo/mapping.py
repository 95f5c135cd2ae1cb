"""Cable route length → servo pulse, for a servo winding its cable on a spool.

Δℓ = ℓ(frame) − ℓ_ref is the change of the cable's route length (anchor, guides, attachment)
from the reference: the first frame, i.e. the cable is tied taut with the character held in
the first frame's pose and the servo at neutral. The spool turns Δθ = direction · Δℓ / r_spool
(a linear drum, notes-fabrication §6), and the pulse is neutral_us + us_per_rad · Δθ, clamped
to [min_us, max_us]. Flags per row: ``clamped_min`` / ``clamped_max`` (the pulse was outside
the limits), ``speed`` (the spool would turn faster than max_speed_rad_s between this frame and
the previous one), ``not_converged`` (the frame's equilibrium solve did not converge). Without
a max_speed_rad_s the limit is 60 % of an SG90's no-load 600 °/s (≈ 6.3 rad/s).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

DEFAULT_MAX_SPEED_RAD_S = 0.6 * math.radians(600.0)
SERVO_KEYS = ("channel", "spool_radius", "neutral_us", "us_per_rad", "min_us", "max_us",
              "direction", "max_speed_rad_s")
POSITIVE_KEYS = ("spool_radius", "us_per_rad", "max_speed_rad_s")  # us_per_rad divides, too


class ServoConfigError(ValueError):
    """The spec's ``servos`` cannot drive the cables; the message names the JSON path."""


class FrameSolutionLike(Protocol):
    frame: int
    tensions: dict[str, float]
    cable_lengths: dict[str, float]
    converged: bool


@dataclass(frozen=True)
class ServoConfig:
    channel: int
    spool_radius: float  # m
    neutral_us: float = 1500.0
    us_per_rad: float = 636.6  # 1000 µs per 90°
    min_us: float = 1000.0
    max_us: float = 2000.0
    direction: int = 1
    max_speed_rad_s: float = DEFAULT_MAX_SPEED_RAD_S

    @classmethod
    def from_spec(cls, cable: str, entry: Any) -> ServoConfig:
        path = f"servos.{cable}"
        if not isinstance(entry, Mapping):
            raise ServoConfigError(f"{path}: must be an object with channel and spool_radius")
        unknown = sorted(set(entry) - set(SERVO_KEYS))
        if unknown:
            raise ServoConfigError(f"{path}.{unknown[0]}: unknown field")
        for key in ("channel", "spool_radius"):
            if key not in entry:
                raise ServoConfigError(f"{path}.{key}: missing")
        for key, value in entry.items():
            _check_field(f"{path}.{key}", key, value)
        config = cls(**entry)
        if config.min_us >= config.max_us:
            raise ServoConfigError(f"{path}: needs min_us < max_us")
        return config

    def pulse_us(self, length_change: float) -> float:
        """Unclamped pulse (µs) for a route length change (m)."""
        spool_angle = self.direction * length_change / self.spool_radius
        return self.neutral_us + self.us_per_rad * spool_angle


def _check_field(path: str, key: str, value: Any) -> None:
    """One servo field's type and range (JSON allows NaN, and a string here would only fail
    later, mid-mapping, as a TypeError)."""
    if key == "channel":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ServoConfigError(f"{path}: must be a whole number >= 0")
        return
    if key == "direction":
        if isinstance(value, bool) or value not in (1, -1):
            raise ServoConfigError(f"{path}: must be 1 or -1")
        return
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ServoConfigError(f"{path}: must be a number")
    if key in POSITIVE_KEYS and value <= 0:
        raise ServoConfigError(f"{path}: must be > 0")


@dataclass(frozen=True)
class ServoSample:
    """One row of the servo trajectory (spec-v1 columns, then the added ones)."""

    frame: int
    time_s: float
    cable: str
    tension_n: float
    length_m: float
    pulse_us: float
    channel: int | None = None
    min_us: float | None = None
    max_us: float | None = None
    flags: tuple[str, ...] = ()


def servos_from_spec(spec: Mapping[str, Any], cables: Sequence[str]) -> dict[str, ServoConfig]:
    servos = spec.get("servos", {})
    if not isinstance(servos, Mapping):
        raise ServoConfigError("servos: must be an object mapping cable names to servos")
    missing = [cable for cable in cables if cable not in servos]
    if missing:
        raise ServoConfigError(f"servos.{missing[0]}: no servo for this cable")
    configs = {cable: ServoConfig.from_spec(cable, servos[cable]) for cable in cables}
    channels = [config.channel for config in configs.values()]
    if len(set(channels)) != len(channels):
        raise ServoConfigError("servos: two cables share a channel")
    return configs


def map_frames(solutions: Sequence[FrameSolutionLike], servos: Mapping[str, ServoConfig],
               fps: float) -> list[ServoSample]:
    """Servo rows for every frame and cable; time 0 is the first frame."""
    if not solutions:
        return []
    first = solutions[0]
    samples = []
    previous: dict[str, float] = {}
    for solution in solutions:
        time_s = (solution.frame - first.frame) / fps
        for cable, servo in servos.items():
            length = solution.cable_lengths[cable]
            raw = servo.pulse_us(length - first.cable_lengths[cable])
            flags = []
            if raw < servo.min_us:
                flags.append("clamped_min")
            if raw > servo.max_us:
                flags.append("clamped_max")
            if cable in previous:
                turn_rate = abs(raw - previous[cable]) / servo.us_per_rad * fps
                if turn_rate > servo.max_speed_rad_s:
                    flags.append("speed")
            if not solution.converged:
                flags.append("not_converged")
            previous[cable] = raw
            samples.append(ServoSample(
                frame=solution.frame, time_s=time_s, cable=cable,
                tension_n=solution.tensions.get(cable, 0.0), length_m=length,
                pulse_us=min(max(raw, servo.min_us), servo.max_us), channel=servo.channel,
                min_us=servo.min_us, max_us=servo.max_us, flags=tuple(flags),
            ))
    return samples
