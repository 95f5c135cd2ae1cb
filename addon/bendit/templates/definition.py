"""Declarative template definitions: parameters, vertices as expressions, coil data, constraints.

Units: lengths in metres, angles in radians. A template is a planar polyline in local 2D
coordinates from (0, 0) to (l, 0) (x along the wire, y the bulge direction); its vertex count
is fixed by the definition, independent of the parameter values. Vertex, coil and constraint
expressions see the parameters, ``l`` and ``pi``; bounds, initial values and constraints also
see the machine symbols ``h_max``, ``d_min``, ``alpha_max`` (radians) and ``r`` (wire radius,
``machine["wire_radius"]`` if given, else l/40). The rotation θ of the template plane about the
wire axis is common to all templates and is not one of ``params``: its bounds are
``THETA_BOUNDS``. See docs/templates.md for the file format.
"""

# ruff: noqa: E741  (l is the paper's template length, method.md §4)

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .expressions import Expression, ExpressionError, ExpressionTuple

THETA_BOUNDS = (-math.pi, math.pi)
KINDS = ("fixed", "tunable")  # red: held during refinement; green: refined
# A coil's end responses move by at most 0.53 % from 40 points per turn (1.5 % at 16), and a
# design wire with coils is lighter: each helix point is a node of it.
COIL_POINTS_PER_TURN = 24
# Hand-tool range for coils (mandrel on a lead screw), in units of the wire radius r and of l:
COIL_RADIUS_RANGE = ("2*r", "0.3*l")  # mandrel radius + r; below 2r the wire cannot wrap
COIL_PITCH_RANGE = ("2.5*r", "0.5*l")  # pitch >= 2.5 r keeps a gap between turns
GEOMETRY_TOL = 1e-9  # relative to l: how far a parameter, a straight, a vertex or the height may pass its limit
BEND_TOL_DEG = 1e-6
# Refinement-box bisections: the box's sides to 1/256 (all together), then 1/64 (each alone).
BOX_BISECTIONS_TOGETHER, BOX_BISECTIONS_ALONE = 8, 6


class TemplateError(ValueError):
    """A template definition that is malformed or inconsistent."""


@dataclass(frozen=True)
class Param:
    name: str
    lower: Expression
    upper: Expression
    initial: Expression
    kind: str  # "fixed" (red) or "tunable" (green)
    levels: int  # database sampling levels
    description: str = ""


MACHINE_SYMBOLS = ("h_max", "d_min", "alpha_max", "r")  # bounds and constraints may use them
MAX_LEVELS = 50  # database sampling levels of one parameter
# Shapes the database samples and checks per template: about 4x the largest built-in's (T7, T8: 2,304).
# Six parameters at 50 levels each had passed and exhausted memory building the grid.
MAX_GRID = 10_000
MAX_THETAS = 36  # plane rotations sampled per shape: each one not 0 or pi costs two solves a shape
TEMPLATE_FIELDS = {"name", "description", "offset", "params", "vertices", "coil", "constraints", "thetas",
                   "generic", "max_samples"}
PARAM_FIELDS = {"name", "lower", "upper", "initial", "kind", "levels", "description"}


def machine_env(machine: dict[str, float]) -> dict[str, float]:
    l = float(machine["template_length"])
    return {"l": l, "h_max": float(machine.get("h_max", 2 * l)), "d_min": float(machine["d_min"]),
            "alpha_max": math.radians(float(machine.get("alpha_max_deg", 120.0))),
            "r": float(machine.get("wire_radius", l / 40))}


class TemplateDef:
    """One template type, built from a definition dictionary (the JSON file format)."""

    def __init__(self, definition: dict[str, Any]):
        try:
            self._parse(definition)
            self._validate()
        except (KeyError, TypeError, ValueError) as exc:  # ExpressionError is a ValueError
            if isinstance(exc, TemplateError):
                raise
            name = definition.get("name", "?") if isinstance(definition, dict) else "?"
            reason = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
            raise TemplateError(f"template {name}: {reason}") from None

    # ---- definition -----------------------------------------------------------------------
    def _parse(self, d: dict[str, Any]) -> None:
        self.definition = json.loads(json.dumps(d))  # a plain copy, for hashing and saving
        self.name: str = str(d["name"])
        _refuse_unknown_fields(d, TEMPLATE_FIELDS, f"template {self.name}")
        if not isinstance(d.get("params", []), list) or not all(isinstance(p, dict) for p in d.get("params", [])):
            raise TemplateError(f"template {self.name}: params must be a list of parameter objects")
        for p in d.get("params", []):
            _refuse_unknown_fields(p, PARAM_FIELDS, f"template {self.name}: parameter {p.get('name', '?')}")
        self.description: str = str(d.get("description", ""))
        self.offset_note: str = str(d.get("offset", ""))
        self.params: list[Param] = []
        for p in d.get("params", []):
            kind = p.get("kind", "tunable")
            if kind not in KINDS:
                raise TemplateError(f"template {self.name}: parameter {p['name']}: kind must be one of {KINDS}")
            where = f"template {self.name}: parameter {p['name']}"
            self.params.append(Param(str(p["name"]), _expression(p["lower"], f"{where}: lower"),
                                     _expression(p["upper"], f"{where}: upper"),
                                     _expression(p["initial"], f"{where}: initial"), kind,
                                     _whole(p.get("levels", 3), f"{where}: levels"),
                                     str(p.get("description", ""))))
        vertices = d["vertices"]
        if not isinstance(vertices, list) or not all(isinstance(v, list) and len(v) == 2 for v in vertices):
            raise TemplateError(f"template {self.name}: vertices must be a list of [x, y] pairs")
        self.vertex_exprs = [(_expression(x, f"template {self.name}: vertex {i} x"),
                              _expression(y, f"template {self.name}: vertex {i} y"))
                             for i, (x, y) in enumerate(vertices)]
        self._vertices = ExpressionTuple([e for xy in self.vertex_exprs for e in xy])
        where = f"template {self.name}"
        self.coil_exprs = None if d.get("coil") is None else _coil(d["coil"], f"{where}: coil")
        self.constraints = _constraints(d.get("constraints", []), f"{where}: constraints")
        thetas = _list(d.get("thetas", ["0", "pi"]), f"{where}: thetas")
        if not 1 <= len(thetas) <= MAX_THETAS:  # none: never sampled, so never retrieved
            raise TemplateError(f"{where}: thetas: needs 1 to {MAX_THETAS} angles, got {len(thetas)}")
        self.theta_samples = [_expression(t, f"{where}: thetas[{i}]") for i, t in enumerate(thetas)]
        self.generic = bool(d.get("generic", False))
        self.max_samples = (None if d.get("max_samples") is None
                            else _whole(d["max_samples"], f"template {self.name}: max_samples"))

    def _validate(self) -> None:
        names = [p.name for p in self.params]
        reserved = {"l", "pi", *MACHINE_SYMBOLS}
        if len(set(names)) != len(names) or reserved & set(names):
            raise TemplateError(f"template {self.name}: parameter names must be unique and not {sorted(reserved)}")
        self._validate_names(set(names))
        if self.max_samples is not None and self.max_samples < 1:
            raise TemplateError(f"template {self.name}: max_samples must be >= 1, got {self.max_samples}")
        for p in self.params:
            if not 1 <= p.levels <= MAX_LEVELS:
                raise TemplateError(f"template {self.name}: parameter {p.name}: levels must be 1..{MAX_LEVELS}, "
                                    f"got {p.levels}")
        grid = math.prod(p.levels for p in self.params)
        if grid > MAX_GRID:
            raise TemplateError(f"template {self.name}: levels: their product, the shapes the database samples, "
                                f"is {grid}; at most {MAX_GRID}")
        if len(self.vertex_exprs) < 2:
            raise TemplateError(f"template {self.name}: needs at least two vertices")
        if self.coil_exprs and not 0 <= self.coil_exprs["segment"] < len(self.vertex_exprs) - 1:
            raise TemplateError(f"template {self.name}: coil segment out of range")
        machine = {"template_length": 1.0, "h_max": 2.0, "d_min": 0.35, "alpha_max_deg": 120.0}
        self.bounds(machine)  # a swapped pair of bounds is refused at load, not at a build
        initial = self.initial_values(machine)
        try:
            v = self._polyline(self._env(initial, 1.0))
        except ExpressionError:  # name the coordinate that fails, not the whole vertex list
            env = self._env(initial, 1.0)
            for i, xy in enumerate(self.vertex_exprs):
                for axis, expression in zip("xy", xy, strict=True):
                    try:
                        expression(env)
                    except ExpressionError as exc:
                        raise TemplateError(f"template {self.name}: vertex {i} {axis} at the initial "
                                            f"values, l = 1: {exc}") from None
            raise
        if np.abs(v[0]).max() > 1e-9 or abs(v[-1, 0] - 1) > 1e-9 or abs(v[-1, 1]) > 1e-9:
            raise TemplateError(f"template {self.name}: vertices must run from (0, 0) to (l, 0); got "
                                f"{v[0].tolist()} .. {v[-1].tolist()} at the initial values, l = 1")

    def _validate_names(self, params: set[str]) -> None:
        """Every name an expression uses is one it may see: a typo would only fail (or silently
        leave the template without samples) once a database build evaluates it."""
        machine = params | {"l", *MACHINE_SYMBOLS}
        uses: list[tuple[str, Expression, set[str]]] = []
        earlier: set[str] = set()
        for p in self.params:  # an initial value may use the parameters before it (initial_values)
            uses += [(f"parameter {p.name} {what}", e, allowed) for what, e, allowed in
                     (("lower", p.lower, machine), ("upper", p.upper, machine),
                      ("initial", p.initial, earlier | {"l", *MACHINE_SYMBOLS}))]
            earlier = earlier | {p.name}
        uses += [(f"vertex {i}", e, params | {"l"}) for i, xy in enumerate(self.vertex_exprs) for e in xy]
        uses += [(f"coil {k}", e, params | {"l"}) for k, e in (self.coil_exprs or {}).items() if k != "segment"]
        uses += [(f"constraint {c!r}", e, machine) for e, c in self.constraints]
        uses += [(f"theta {e.source!r}", e, set()) for e in self.theta_samples]
        for where, expression, allowed in uses:
            unknown = sorted(expression.names - allowed)
            if unknown:
                raise TemplateError(f"template {self.name}: {where} uses unknown name(s) {', '.join(unknown)} "
                                    f"(it may use {', '.join(sorted(allowed)) or 'numbers and pi only'})")

    @property
    def is_coil(self) -> bool:
        return self.coil_exprs is not None

    @property
    def param_names(self) -> list[str]:
        return [p.name for p in self.params]

    @property
    def tunable_names(self) -> list[str]:
        return [p.name for p in self.params if p.kind == "tunable"]

    @property
    def num_vertices(self) -> int:
        return len(self.vertex_exprs)

    def __repr__(self) -> str:
        return f"TemplateDef({self.name!r}, params={self.param_names})"

    # ---- geometry -------------------------------------------------------------------------
    def _env(self, values: dict[str, float], l: float, extra: dict[str, float] | None = None) -> dict[str, float]:
        env = {"l": float(l), **(extra or {})}
        for p in self.params:
            if p.name not in values:
                raise KeyError(f"template {self.name}: missing value of parameter {p.name!r}")
            env[p.name] = float(values[p.name])
        return env

    def vertices(self, values: dict[str, float], l: float) -> np.ndarray:
        """(k, 2) planar rest polyline from (0, 0) to (l, 0); k is fixed for the template.
        TemplateError naming the template and the values where an expression has no value (a
        user's sqrt of a negative inside the box its grid checks passed)."""
        env = self._env(values, l)
        try:
            return self._polyline(env)
        except (ArithmeticError, ValueError) as exc:
            at = ", ".join(f"{p.name} = {env[p.name]:.6g}" for p in self.params)
            raise TemplateError(f"template {self.name}: its vertices have no value at {at} ({exc})") from None

    def _polyline(self, env: dict[str, float]) -> np.ndarray:
        return np.array(self._vertices(env), dtype=float).reshape(-1, 2)

    def coil(self, values: dict[str, float], l: float) -> dict[str, float] | None:
        """Coil data or None: the helix is wound on vertex segment ``segment`` (its chord)."""
        if self.coil_exprs is None:
            return None
        env = self._env(values, l)
        radius, turns, pitch = (float(self.coil_exprs[k](env)) for k in ("radius", "turns", "pitch"))
        axial = turns * pitch
        helix = turns * math.hypot(2 * math.pi * radius, pitch)
        return {"segment": self.coil_exprs["segment"], "radius": radius, "turns": turns, "pitch": pitch,
                "axial_length": axial, "wire_length": helix, "extra_wire_length": helix - axial}

    def simulation_polyline(self, values: dict[str, float], l: float) -> np.ndarray:
        """(K, 3) shape used for mechanics: the planar polyline (z = 0), with a coil's chord
        replaced by the real helix. The helix axis is the chord (along x); the wire leaves the
        chord start tangent to the cylinder of radius R at y = 0 and winds towards +y/+z:
        (x0 + p t / 2π, R (1 − cos t), R sin t), t ∈ [0, 2π N]; N whole turns bring it back to
        the chord's end. K is fixed for the template (COIL_POINTS_PER_TURN per turn)."""
        v2 = self.vertices(values, l)
        pts = np.zeros((len(v2), 3))
        pts[:, :2] = v2
        c = self.coil(values, l)
        if c is None:
            return pts
        i = c["segment"]
        n = max(1, int(round(c["turns"] * COIL_POINTS_PER_TURN)))
        t = np.linspace(0.0, 2 * math.pi * c["turns"], n + 1)
        x0 = pts[i]
        helix = np.column_stack((x0[0] + c["pitch"] * t / (2 * math.pi),
                                 x0[1] + c["radius"] * (1 - np.cos(t)), c["radius"] * np.sin(t)))
        helix[-1] = pts[i + 1]  # exact end: the chord's end vertex
        return np.vstack([pts[: i + 1], helix[1:-1], pts[i + 1:]])

    def wire_length(self, values: dict[str, float], l: float) -> float:
        p = self.simulation_polyline(values, l)
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    # ---- bounds ---------------------------------------------------------------------------
    def bounds(self, machine: dict[str, float]) -> dict[str, tuple[float, float]]:
        """Declared bounds of every parameter for this machine (the database samples this box)."""
        env = machine_env(machine)
        box = {}
        for p in self.params:
            try:
                box[p.name] = (p.lower(env), p.upper(env))
            except ExpressionError as exc:
                raise TemplateError(f"template {self.name}: parameter {p.name}: bounds for the machine "
                                    f"l = {env['l']:g} m: {exc}") from None
            if not all(math.isfinite(b) for b in box[p.name]):
                raise TemplateError(f"template {self.name}: parameter {p.name}: bounds "
                                    f"{box[p.name][0]:g}..{box[p.name][1]:g} are not finite")
        empty = [f"{n}: lower {lo:.6g} > upper {hi:.6g}" for n, (lo, hi) in box.items() if not lo <= hi]
        if empty:  # an empty box would leave the template without samples, silently
            raise TemplateError(f"template {self.name}: parameter {'; '.join(empty)} for the machine "
                                f"l = {env['l']:g}, h_max = {env['h_max']:g}, d_min = {env['d_min']:g} m")
        return box

    def initial_values(self, machine: dict[str, float]) -> dict[str, float]:
        env = machine_env(machine)
        values: dict[str, float] = {}
        for p in self.params:  # an initial value may refer to earlier parameters
            try:
                values[p.name] = p.initial({**env, **values})
            except ExpressionError as exc:
                raise TemplateError(f"template {self.name}: parameter {p.name}: initial value for the "
                                    f"machine l = {env['l']:g} m: {exc}") from None
        return values

    def tunable_bounds(self, machine: dict[str, float], values: dict[str, float] | None = None,
                       accept: Callable[[dict[str, float]], bool] | None = None,
                       ) -> dict[str, tuple[float, float]]:
        """Bounds of the tunable (green) parameters for refinement.

        Without ``values``: the declared bounds. With ``values`` (a fabricable instance; the
        fixed parameters and w are held at it): a box about ``values`` inside the declared one on
        which every point of a 3^g grid (corners, edge midpoints, centre) passes ``check``: all
        2g half-sides grow together by bisection, then each alone (greedily, in parameter
        order: a side that trades against another, e.g. two tops sharing the fit constraint,
        goes to the first). The constraints are smooth and mostly monotone in each parameter,
        so the box is fabricable in practice (refinement should still re-check its result). If
        ``values`` itself fails the check, the declared bounds are returned unchanged.
        ``accept``: what every point of the box must pass instead of the check (a template in
        series keeps its strict ends, say).
        """
        declared = {n: b for n, b in self.bounds(machine).items() if n in self.tunable_names}

        def passes(point: dict[str, float]) -> bool:
            return accept(point) if accept is not None else self.is_fabricable(point, machine)

        if values is None or not declared or not passes(values):
            return declared
        hi = np.array([declared[n][1] for n in declared])
        lo_box = np.array([declared[n][0] for n in declared])
        v = np.array([values[n] for n in declared])
        names = list(declared)
        g = len(names)
        corners = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * g, indexing="ij")).reshape(g, -1).T
        corners = corners[np.any(corners != 0, axis=1)]  # the centre is ``values``, known to pass

        def box(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # t[:g] lower sides, t[g:] upper
            return v - t[:g] * (v - lo_box), v + t[g:] * (hi - v)

        # Trials share most grid points (growing one side moves only the points on it), and a
        # box that fails usually fails where the last one did: remember both.
        verdicts: dict[tuple[float, ...], bool] = {}
        order = list(range(len(corners)))

        def fabricable(t: np.ndarray) -> bool:
            a, b = box(t)
            for k, i in enumerate(order):
                point = np.where(corners[i] < 0, a, np.where(corners[i] > 0, b, v))
                key = tuple(point.tolist())
                if key not in verdicts:
                    verdicts[key] = passes({**values, **dict(zip(names, point, strict=True))})
                if not verdicts[key]:
                    order.insert(0, order.pop(k))
                    return False
            return True

        # Grow all 2g half-directions together, then each one alone as far as it stays fabricable.
        t = np.ones(2 * g)
        if not fabricable(t):
            lo_t, hi_t = 0.0, 1.0
            for _ in range(BOX_BISECTIONS_TOGETHER):
                mid = (lo_t + hi_t) / 2
                lo_t, hi_t = (mid, hi_t) if fabricable(np.full(2 * g, mid)) else (lo_t, mid)
            t = np.full(2 * g, lo_t)
            for k in range(2 * g):
                trial = t.copy()
                trial[k] = 1.0
                if fabricable(trial):
                    t = trial
                    continue
                a, b = t[k], 1.0
                for _ in range(BOX_BISECTIONS_ALONE):
                    mid = (a + b) / 2
                    trial[k] = mid
                    a, b = (mid, b) if fabricable(trial) else (a, mid)
                t[k] = a
        a, b = box(t)
        return {n: (float(a[k]), float(b[k])) for k, n in enumerate(names)}

    # ---- fabricability --------------------------------------------------------------------
    def check(self, values: dict[str, float], machine: dict[str, float], strict_ends: bool = False,
              quick: bool = False) -> list[str]:
        """Problems that make this instance unfabricable on ``machine`` (empty: fabricable).

        Checked on the planar rest polyline, with the wire continuing straight along the x axis
        beyond both ends: every bend (including one at an end point, against the x axis) ≤
        α_max; every straight between two bends ≥ d_min (collinear runs count as one straight;
        the straights through the template's end points continue into the neighbouring wire
        and are checked on the assembled rod, or here with ``strict_ends``: then each must be
        ≥ d_min/2, so templates in series keep d_min between their bends; an empty one would
        leave the neighbour's d_min/2 alone between two bends); |y| ≤ h_max
        (a coil adds its diameter); no two non-adjacent straights closer than the wire diameter
        2r (including the neighbouring wire on the x axis; two straights joined by a single
        straight must merely not cross); every parameter within its declared
        bounds; every declared constraint ≥ 0; a coil's radius and pitch within the hand-tool
        range (COIL_RADIUS_RANGE, COIL_PITCH_RANGE) and its chord equal to turns × pitch.
        ``quick``: the verdict only (empty or not); the costly geometric tests are skipped once
        a problem is found.
        """
        env = machine_env(machine)
        l = env["l"]
        problems: list[str] = []
        tol = GEOMETRY_TOL * l
        for p in self.params:
            lo, hi = p.lower(env), p.upper(env)
            x = float(values[p.name])
            if not (lo - tol <= x <= hi + tol):
                problems.append(f"parameter bounds: {p.name} = {x:.6g} outside [{lo:.6g}, {hi:.6g}]")
        if quick and problems:
            return problems
        full_env = self._env(values, l, {k: v for k, v in env.items() if k != "l"})
        for expr, message in self.constraints:
            try:
                if expr(full_env) < -tol:
                    problems.append(f"constraint: {message}")
            except ExpressionError as exc:
                problems.append(f"constraint: {message} ({exc})")
        try:
            v = self.vertices(values, l)
        except ExpressionError as exc:
            return [*problems, f"geometry: {exc}"]
        if not np.all(np.isfinite(v)):
            return [*problems, "geometry: non-finite vertex"]
        if np.linalg.norm(v[0]) > 1e-7 * l or np.linalg.norm(v[-1] - [l, 0]) > 1e-7 * l:
            problems.append(f"end points: the polyline must run from (0, 0) to (l, 0), got {v[0]} .. {v[-1]}")
        if quick and problems:
            return problems
        try:
            coil = self.coil(values, l)
        except ExpressionError as exc:
            return [*problems, f"coil: {exc}"]
        problems += _polyline_problems(v, env, strict_ends, coil, quick)
        if coil is not None:
            r_lo, r_hi = (e(env) for e in _COIL_RADIUS_BOUNDS)
            p_lo, p_hi = (e(env) for e in _COIL_PITCH_BOUNDS)
            if not r_lo - tol <= coil["radius"] <= r_hi + tol:
                problems.append(f"coil radius: {coil['radius'] * 1e3:.3g} mm outside the hand tool's range "
                                f"[{r_lo * 1e3:.3g}, {r_hi * 1e3:.3g}] mm")
            if not p_lo - tol <= coil["pitch"] <= p_hi + tol:
                problems.append(f"coil pitch: {coil['pitch'] * 1e3:.3g} mm outside the hand tool's range "
                                f"[{p_lo * 1e3:.3g}, {p_hi * 1e3:.3g}] mm")
            i = coil["segment"]
            chord = float(np.linalg.norm(v[i + 1] - v[i]))
            if abs(chord - coil["axial_length"]) > 1e-6 * l:
                problems.append(f"coil chord: {chord * 1e3:.4g} mm must equal turns × pitch = "
                                f"{coil['axial_length'] * 1e3:.4g} mm")
            if abs(coil["turns"] - round(coil["turns"])) > 1e-9:
                problems.append("coil turns: must be whole so the wire leaves along the chord")
        return problems

    def is_fabricable(self, values: dict[str, float], machine: dict[str, float]) -> bool:
        return not self.check(values, machine, quick=True)


# Compiled once: compiling them in every check had cost a coil's check half its time.
_COIL_RADIUS_BOUNDS = tuple(Expression(e) for e in COIL_RADIUS_RANGE)
_COIL_PITCH_BOUNDS = tuple(Expression(e) for e in COIL_PITCH_RANGE)


def bends_and_straights(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corners of a planar polyline with straight wire along x beyond both ends.

    Returns (corner points (m, 2), bend angles (m,) in radians, straight lengths (m + 1,)):
    zero-length segments are dropped and collinear runs merged; straights[0] runs from (0, 0)
    to the first corner and straights[-1] from the last corner to the end point (the end
    pieces may be empty if a corner sits on an end point).
    """
    from .. import _native  # imported here: defining and drawing templates needs no core

    return _native.planar_corners(np.asarray(v, float)[:, :2], BEND_TOL_DEG)


def _polyline_problems(v: np.ndarray, env: dict[str, float], strict_ends: bool,
                       coil: dict[str, float] | None, quick: bool = False) -> list[str]:
    from .. import _native

    problems = []
    l, d_min, alpha_max = env["l"], env["d_min"], env["alpha_max"]
    corners, angles, straights = bends_and_straights(v)
    for c, a in zip(corners, angles, strict=True):
        if a > alpha_max + 1e-9:
            problems.append(f"bend angle: {math.degrees(a):.1f}° at ({c[0] * 1e3:.2f}, {c[1] * 1e3:.2f}) mm "
                            f"exceeds α_max = {math.degrees(alpha_max):.0f}°")
    for k, s in enumerate(straights):
        is_end = k == 0 or k == len(straights) - 1
        if is_end and len(straights) > 1:
            if strict_ends and s < d_min / 2 - GEOMETRY_TOL * l:
                where = "start" if k == 0 else "end"
                problems.append(f"end straight: {s * 1e3:.2f} mm at the template's {where} is shorter than "
                                f"d_min/2 = {d_min / 2 * 1e3:.2f} mm")
            continue
        if len(straights) == 1:
            continue
        if s < d_min - GEOMETRY_TOL * l:
            problems.append(f"straight length: {s * 1e3:.2f} mm between bends is shorter than "
                            f"d_min = {d_min * 1e3:.2f} mm")
    if v[:, 0].min() < -GEOMETRY_TOL * l or v[:, 0].max() > l * (1 + GEOMETRY_TOL):
        problems.append(f"extent: the shape leaves its stretch 0 ≤ x ≤ l (x from {v[:, 0].min() * 1e3:.2f} "
                        f"to {v[:, 0].max() * 1e3:.2f} mm), so it would collide with a neighbour in series")
    height = float(np.abs(v[:, 1]).max())
    if coil is not None:
        height = max(height, float(np.abs(v[coil['segment'], 1])) + 2 * coil["radius"])
    if height > env["h_max"] + GEOMETRY_TOL * l:
        problems.append(f"height: {height * 1e3:.2f} mm exceeds h_max = {env['h_max'] * 1e3:.2f} mm")
    if quick and problems:
        return problems
    # Self-intersection (with a clearance of one wire diameter), against the neighbouring wire too.
    pts = np.vstack([[-l, 0.0], v, [2 * l, 0.0]])
    # Pieces joined by one short piece are kept apart by α_max: only a crossing counts there.
    close = _native.first_close_pair(pts, 2 * env["r"], 1e-12 * l)
    if close is not None:
        a, b, d = close
        problems.append(f"self-intersection: wire pieces {a} and {b} come within {d * 1e3:.2f} mm "
                        f"(< wire diameter {2 * env['r'] * 1e3:.2f} mm)")
    return problems


def _expression(source: Any, where: str) -> Expression:
    try:
        return Expression(source)
    except ExpressionError as exc:
        raise TemplateError(f"{where}: {exc}") from None


COIL_FIELDS = {"segment", "radius", "turns", "pitch"}


def _list(value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):  # a string would be read character by character
        raise TemplateError(f"{where}: must be a list, got {value!r}")
    return value


def _object(value: Any, where: str, required: set[str], optional: frozenset[str] = frozenset()) -> dict[str, Any]:
    fields = required | optional
    if not isinstance(value, dict):
        raise TemplateError(f"{where}: must be an object with {', '.join(sorted(fields))}, got {value!r}")
    _refuse_unknown_fields(value, fields, where)
    missing = sorted(k for k in required if k not in value)
    if missing:
        raise TemplateError(f"{where}: missing field(s) {', '.join(missing)}")
    return value


def _coil(value: Any, where: str) -> dict[str, Any]:
    coil = _object(value, where, COIL_FIELDS)
    return {"segment": _whole(coil["segment"], f"{where}: segment"),
            **{k: _expression(coil[k], f"{where}: {k}") for k in ("radius", "turns", "pitch")}}


def _constraints(value: Any, where: str) -> list[tuple[Expression, str]]:
    out = []
    for i, item in enumerate(_list(value, where)):
        c = _object(item, f"{where}[{i}]", {"expr"}, frozenset({"message"}))
        message = c.get("message", c["expr"])
        if not isinstance(message, str):
            raise TemplateError(f"{where}[{i}]: message: must be text, got {message!r}")
        out.append((_expression(c["expr"], f"{where}[{i}]: expr"), message))
    return out


def _whole(value: Any, where: str) -> int:
    whole = isinstance(value, int) or (isinstance(value, float) and value.is_integer())
    if isinstance(value, bool) or not whole:
        raise TemplateError(f"{where}: must be a whole number, got {value!r}")
    return int(value)


def _refuse_unknown_fields(d: dict[str, Any], known: set[str], where: str) -> None:
    """A misspelt field (``constraint`` for ``constraints``) would be silently ignored."""
    unknown = sorted(set(d) - known)
    if unknown:
        raise TemplateError(f"{where}: unknown field(s) {', '.join(unknown)}")


def load_template_file(path: str | Path) -> list[TemplateDef]:
    """Template definitions from a JSON file: one definition object, or a list of them, or
    ``{"templates": [...]}``."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    if isinstance(data, dict) and "templates" in data:
        data = data["templates"]
    if isinstance(data, dict):
        data = [data]
    if not isinstance(data, list) or not all(isinstance(d, dict) for d in data):
        raise TemplateError(f"{path}: needs a template object, a list of them, or {{\"templates\": [...]}}")
    templates = [TemplateDef(d) for d in data]
    names = [t.name for t in templates]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:  # registered one after the other, the second would silently replace the first
        raise TemplateError(f"{path}: template {twice[0]} is defined twice")
    return templates
