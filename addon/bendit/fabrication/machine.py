"""The bender's limits and settings, read from a result's embedded spec (``spec.machine``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..spec.defaults import machine_defaults
from ..spec.validate import validate_field
from .errors import FabricationError

# Documented defaults when the spec leaves them out (docs/fabrication.md, "Summary").
DEFAULT_FEED_SPEED = 0.02  # m/s, a desktop bender's wire feed
DEFAULT_BEND_SPEED_DEG_S = 90.0


@dataclass(frozen=True)
class Machine:
    d_min: float  # m, shortest straight between two bends
    alpha_max: float  # rad, largest bend angle
    wire_radius: float  # m
    pin_radius: float = 0.0  # m, centreline bend radius around the pin
    feed_speed: float = DEFAULT_FEED_SPEED  # m/s
    bend_speed: float = math.radians(DEFAULT_BEND_SPEED_DEG_S)  # rad/s
    springback_table: str | list[list[float]] | None = None  # CSV path or (cmd, achieved) pairs
    gcode: dict[str, Any] = field(default_factory=dict)


def machine_from_result(result: dict[str, Any]) -> Machine:
    """The machine of ``result["spec"]`` (``machine`` and ``material.radius``); limits the
    spec leaves out come from the wire radius (bendit.spec.defaults.machine_defaults)."""
    spec = result.get("spec")
    if "bendit_spec" in result and "bendit_result" not in result:
        raise FabricationError("(root): this is a design spec, not a result: run simulate or design on it first")
    version = result.get("bendit_result")
    if isinstance(version, bool) or version != 1:
        raise FabricationError(f"bendit_result: must be 1 (a result of simulate or design, spec v1), "
                               f"got {version!r}")
    if not isinstance(spec, dict):
        raise FabricationError("spec: the result embeds no spec (needed for the machine limits)")
    try:
        radius = float(spec["material"]["radius"])
        defaults = machine_defaults(radius)
    except (KeyError, TypeError, ValueError):
        raise FabricationError("spec.material.radius: missing or not a number > 0") from None
    problems = validate_field("machine", spec.get("machine", {}), "spec.machine")
    if problems:  # a hand-edited result: its limits would make a wrong program
        raise FabricationError("\n".join(problems))
    machine = {**defaults, **spec.get("machine", {})}
    return Machine(
        d_min=float(machine["d_min"]),
        alpha_max=math.radians(float(machine["alpha_max_deg"])),
        wire_radius=radius,
        pin_radius=float(machine.get("pin_radius", 0.0)),
        feed_speed=float(machine.get("feed_speed", DEFAULT_FEED_SPEED)),
        bend_speed=math.radians(float(machine.get("bend_speed_deg_s", DEFAULT_BEND_SPEED_DEG_S))),
        springback_table=machine.get("springback_table"),
        gcode=dict(machine.get("gcode", {})),
    )
