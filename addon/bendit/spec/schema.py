"""Declarative description of every field of the design spec (docs/spec.md).

``validate.py`` walks this description to check types, required fields, numeric bounds and
unknown fields; ``defaults.py`` walks it to fill the static defaults. Checks that relate several
fields (geometry, references between names, orderings) live in ``validate.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

NO_DEFAULT: Any = object()


@dataclass(frozen=True)
class Number:
    """A finite JSON number, never a bool; bounds are optional, ``integer`` demands an int."""

    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    integer: bool = False
    one_of: tuple[int, ...] = ()

    def bounds_text(self) -> str:
        """The bound as the validator states it: ``> 0``, ``>= 0``, ``in [0, 1]``, ``in (0, 1]``."""
        if self.one_of:
            return "one of " + ", ".join(str(choice) for choice in self.one_of)
        low = self.gt if self.gt is not None else self.ge
        opening = "(" if self.gt is not None else "["
        if low is not None and self.le is not None:
            return f"in {opening}{_bound(low)}, {_bound(self.le)}]"
        if self.gt is not None:
            return f"> {_bound(self.gt)}"
        if self.ge is not None:
            return f">= {_bound(self.ge)}"
        return f"<= {_bound(self.le)}" if self.le is not None else ""

    def accepts(self, value: float) -> bool:
        if self.one_of:
            return value in self.one_of
        return not (
            (self.gt is not None and value <= self.gt)
            or (self.ge is not None and value < self.ge)
            or (self.le is not None and value > self.le)
        )


def _bound(value: float) -> str:
    """A bound as written: whole numbers in full (2147483647, not 2.14748e+09)."""
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


@dataclass(frozen=True)
class Const:
    """An integer that must equal ``value`` (the format version)."""

    value: int


@dataclass(frozen=True)
class String:
    """A non-empty string, restricted to ``choices`` when given."""

    choices: tuple[str, ...] = ()


@dataclass(frozen=True)
class Name:
    """A string that names a thing of ``kind`` (rod, cable, marker, pose); unique per kind."""

    kind: str


@dataclass(frozen=True)
class Ref:
    """A string that must be the name of an existing thing of ``kind``."""

    kind: str


@dataclass(frozen=True)
class Vector:
    """Exactly ``length`` finite numbers, each at most ``limit`` in magnitude if one is set."""

    length: int = 3
    limit: float | None = None


@dataclass(frozen=True)
class Array:
    """A list of ``item``; ``noun`` names the items in the wrong-length message."""

    item: Node
    min_items: int = 0
    max_items: int | None = None
    noun: str = "items"


@dataclass(frozen=True)
class Map:
    """An object whose keys are references to names of ``key_kind``."""

    key_kind: str
    value: Node


@dataclass(frozen=True)
class Object:
    """An object with exactly these fields; any other key is an error naming it."""

    fields: dict[str, Field]


@dataclass(frozen=True)
class TemplateDefinition:
    """A user template in the declarative format of docs/templates.md, checked by bendit.templates."""


@dataclass(frozen=True)
class Either:
    """One of ``alternatives``, chosen by the value's JSON type (each type at most once)."""

    alternatives: tuple[Node, ...]


Node = Number | Const | String | Name | Ref | Vector | Array | Map | Object | Either | TemplateDefinition


@dataclass(frozen=True)
class Field:
    node: Node
    required: bool = False
    default: Any = NO_DEFAULT


def required(node: Node) -> Field:
    return Field(node, required=True)


def optional(node: Node, default: Any = NO_DEFAULT) -> Field:
    return Field(node, default=default)


POSITIVE = Number(gt=0)
NON_NEGATIVE = Number(ge=0)
ARC_FRACTION = Number(ge=0, le=1)  # s: 0 at a rod's first point, 1 at its last
VEC3 = Vector(3)
# Positions (m): a wire character fits in a kilometre; beyond, errors and lengths overflow.
MAX_COORDINATE_M = 1e3
POSITION = Vector(3, limit=MAX_COORDINATE_M)
INDEX = Number(integer=True, ge=0)  # channels, slots: 0-based
# A micrometre: the machine defaults scale with the radius (defaults.py) and underflow far below.
MIN_WIRE_RADIUS_M = 1e-6
# A metre: far beyond any wire, still far from where the defaults that scale with it overflow.
MAX_WIRE_RADIUS_M = 1.0
# A rest-polyline vertex turning by this or more is kept as a node when resampling.
CORNER_ANGLE_DEG = 15.0

STAGES = ("material", "generic", "fabricable")
TEMPLATE_TYPES = tuple(f"T{i}" for i in range(12))
ALGORITHMS = ("by_stage", "auto", "mma", "ccsaq", "slsqp")
STAGE1_STIFFNESS = ("shared", "per_pose")
TEMPLATE_CHOICES = ("similarity", "wire")
SUPPORT_TYPES = ("clamp", "pin")
ROD_ENDS = ("start", "end")
GCODE_AXES = ("X", "Y", "Z", "A", "B", "C", "U", "V", "W")

ON_ROD = {"rod": required(Ref("rod")), "s": required(ARC_FRACTION)}

LOAD = Object({**ON_ROD, "force": required(VEC3)})  # newtons, world frame, dead load
MASS = Object({**ON_ROD, "mass": required(NON_NEGATIVE)})  # kilograms, weight under gravity
# The offset is a rigid arm (world coordinates in the rest shape) to the pulley or eyelet.
CABLE_POINT = Object({**ON_ROD, "offset": optional(POSITION, [0.0, 0.0, 0.0])})
ROD_END = Object({"rod": required(Ref("rod")), "end": required(String(ROD_ENDS))})

MATERIAL = Object(
    {
        "youngs_modulus": required(POSITIVE),  # Pa
        "shear_modulus": required(POSITIVE),  # Pa
        "yield_strength": required(POSITIVE),  # Pa
        "density": required(NON_NEGATIVE),  # kg/m^3
        "radius": required(POSITIVE),  # m (MIN_WIRE_RADIUS_M to MAX_WIRE_RADIUS_M: validate.py)
    }
)

GCODE = Object(
    {
        "feed_axis": optional(String(GCODE_AXES)),
        "bend_axis": optional(String(GCODE_AXES)),
        "rotate_axis": optional(String(GCODE_AXES)),
        "units_per_mm": optional(POSITIVE),
        "units_per_deg": optional(POSITIVE),
        "pin_up": optional(String()),
        "pin_down": optional(String()),
        "pin_cross_deg": optional(NON_NEGATIVE),
    }
)

# Defaults of the first four come from the wire radius (defaults.machine_defaults).
MACHINE = Object(
    {
        "template_length": optional(POSITIVE),  # m, end-to-end length l of every template
        "h_max": optional(POSITIVE),  # m
        "d_min": optional(POSITIVE),  # m, shortest straight between bends
        "alpha_max_deg": optional(Number(gt=0, le=180)),
        "pin_radius": optional(NON_NEGATIVE),  # m
        "feed_speed": optional(POSITIVE),  # m/s
        "bend_speed_deg_s": optional(POSITIVE),
        # A calibration file, or [commanded_deg, achieved_deg] pairs.
        "springback_table": optional(Either((String(), Array(Vector(2))))),
        "gcode": optional(GCODE),
    }
)

# No numeric default for segment_length: it depends on the rod and the machine (defaults.py).
COIL_TYPES = ("T9", "T10", "T11")  # the built-in coils
# A helix of the rest polyline wound by hand after bending: the bender makes its stretch as the
# chord (docs/fabrication.md). A design's result spec lists its coil templates so. Its type is a
# built-in coil or a user template with a coil of the spec's own options.user_templates, which
# only the spec as a whole tells: validate.py checks it.
COIL = Object(
    {
        "type": required(String()),
        "s_start": required(ARC_FRACTION),
        "s_end": required(ARC_FRACTION),
        "params": required(Object({"radius": required(POSITIVE), "turns": required(POSITIVE),
                                   "pitch": required(POSITIVE)})),  # m, count, m per turn; as placed
    }
)

ROD = Object(
    {
        "name": required(Name("rod")),
        "points": required(Array(POSITION, min_items=2, noun="points")),  # m, rest polyline
        "segment_length": optional(POSITIVE),  # m, target edge length after resampling
        "corner_angle_deg": optional(Number(ge=0, le=180), CORNER_ANGLE_DEG),
        "coils": optional(Array(COIL)),  # extension
    }
)

JOINT = Object({"a": required(ROD_END), "b": required(ROD_END)})

SUPPORT = Object({**ON_ROD, "type": required(String(SUPPORT_TYPES))})

CABLE = Object(
    {
        "name": required(Name("cable")),
        "attach": required(CABLE_POINT),
        "guides": optional(Array(CABLE_POINT), []),
        "anchor": required(POSITION),  # m, the external pulley
        # [[lo], [hi]]: the anchor is optimised inside this box; without it the anchor is fixed.
        "anchor_box": optional(Array(POSITION, min_items=2, max_items=2, noun="corners [lo, hi]")),
        "max_tension": optional(NON_NEGATIVE),  # N; absent means unbounded
    }
)

# A marker on the straight chord between its wire point and the one at chord.s, a fraction
# `weight` of the way (a design result's markers inside a template, where no wire passes).
CHORD = Object({"s": required(ARC_FRACTION), "weight": required(ARC_FRACTION)})
MARKER = Object({"name": required(Name("marker")), **ON_ROD, "chord": optional(CHORD)})

POSE = Object(
    {
        "name": required(Name("pose")),
        "targets": optional(Map("marker", POSITION), {}),  # m
        "tensions": optional(Map("cable", NON_NEGATIVE), {}),  # N; missing cables get 0
        "loads": optional(Array(LOAD), []),  # in this pose only, on top of the top-level loads
    }
)

# A hobby servo winding the cable on a spool: pulse = neutral + direction*us_per_rad*angle.
SERVO = Object(
    {
        "channel": required(INDEX),
        "spool_radius": required(POSITIVE),  # m
        "neutral_us": optional(Number(), 1500.0),
        "us_per_rad": optional(POSITIVE, 636.6),  # 1000 us per 90 degrees
        "min_us": optional(Number(), 1000.0),
        "max_us": optional(Number(), 2000.0),
        "direction": optional(Number(integer=True, one_of=(-1, 1)), 1),
        "max_speed_rad_s": optional(POSITIVE),
    }
)

TEMPLATE_PIN = Object(
    {
        "rod": required(Ref("rod")),
        "slot": required(INDEX),  # 0-based template slot along the rod, from its start
        "type": required(String()),  # a built-in (TEMPLATE_TYPES) or one of options.user_templates
    }
)

# Counts the native core keeps in a C int; threads beyond any machine's cores.
MAX_COUNT = 2**31 - 1
MAX_THREADS = 1024

OPTIONS = Object(
    {
        "max_iterations": optional(Number(integer=True, gt=0, le=MAX_COUNT), 500),
        "tolerance": optional(POSITIVE, 1e-6),
        "cable_weight": optional(NON_NEGATIVE, 1e-6),
        "stages": optional(Array(String(STAGES)), list(STAGES)),
        "sparsity_weight": optional(NON_NEGATIVE, 4e-3),
        "sparsity_alpha": optional(Number(gt=2), 4.0),
        # Stage 1: one stiffness per edge for all poses, or one per pose (the paper's)
        "stage1_stiffness": optional(String(STAGE1_STIFFNESS), "shared"),
        "stress_limit": optional(Number(gt=0, le=1), 1.0),  # fraction of the yield strength
        "threads": optional(Number(integer=True, ge=1, le=MAX_THREADS)),  # absent: the CLI --threads or all cores
        # auto: SLSQP for stages of up to 200 variables, MMA above (native/design/optimizer.cpp);
        # by_stage: MMA, then SLSQP on the template stages (core/template_stages.py _two_legs)
        "algorithm": optional(String(ALGORITHMS), "by_stage"),
        "template_pins": optional(Array(TEMPLATE_PIN), []),
        # fabricable templates of the user's own, for this design (docs/templates.md)
        "user_templates": optional(Array(TemplateDefinition()), []),
        # Stage 3: the retrieved matches, or also picks chosen in the wire (core/wire_choice.py)
        "template_choice": optional(String(TEMPLATE_CHOICES), "similarity"),
        # Stage 1's stiffness stays above 1e-3 of the round wire's: a factor near 1 labels nothing.
        "label_threshold": optional(Number(gt=0, le=0.99), 0.2),
        # stop a stage after this many evaluations without a 1e-3 relative gain (0: never)
        "stall_evaluations": optional(Number(integer=True, ge=0, le=MAX_COUNT), 40),
    }
)

SPEC = Object(
    {
        "bendit_spec": required(Const(1)),
        "material": required(MATERIAL),
        "machine": optional(MACHINE),
        "gravity": optional(VEC3, [0.0, 0.0, 0.0]),  # m/s^2
        "rods": required(Array(ROD, min_items=1, noun="rod")),
        "joints": optional(Array(JOINT), []),
        "supports": optional(Array(SUPPORT), []),
        "loads": optional(Array(LOAD), []),
        "masses": optional(Array(MASS), []),
        "cables": optional(Array(CABLE), []),
        "markers": optional(Array(MARKER), []),
        "poses": required(Array(POSE, min_items=1, noun="pose")),
        "servos": optional(Map("cable", SERVO), {}),
        "options": optional(OPTIONS, {}),
    }
)
