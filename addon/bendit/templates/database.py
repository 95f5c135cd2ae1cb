"""The similarity database: sampled generic and fabricable templates, their responses, all scores.

File format (version ``FORMAT_VERSION``), little endian:

    8 bytes   magic b"BENDITDB"
    uint32    format version
    uint32    header length H
    H bytes   header, UTF-8 JSON: {"settings": ..., "generic": {"names", "params"},
              "fabricable": [[type, {param: value}, theta], ...], "build_seconds", "created",
              "solves", "unconverged"}; sample parameters are JSON numbers (exact doubles)
    float32   generic responses   (nG, 20, 3)   loaded-end displacements, metres
    float32   fabricable responses (nI, 20, 3)
    float32   scores               (nG, nI)     s(p_G, p_I)
    32 bytes  SHA-256 of everything above

The file lives in the per-user cache directory (``cache_dir()``), named for the wire radius
and a digest of the material and machine (``database_path``); ``load_database`` rebuilds it
when it is missing, damaged (bad magic, version, length or checksum) or built for other
settings (material, radius, machine, loads, resolution, sample counts, or any template
definition).
"""

# ruff: noqa: E741  (l is the paper's template length, method.md §4)

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import struct
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..io_atomic import write_bytes_atomic, write_problem
from . import similarity as sim
from .definition import COIL_POINTS_PER_TURN, TemplateDef, TemplateError
from .library import GENERIC_NAME, fabricable_templates, get_template, is_builtin, user_definitions

MAGIC = b"BENDITDB"
FORMAT_VERSION = 1
DEFAULT_MAX_PER_TEMPLATE = 60
Progress = Callable[[int, int], None]


def cache_dir() -> Path:
    """$BENDIT_CACHE_DIR, else $XDG_CACHE_HOME/bendit, else ~/.cache/bendit."""
    if os.environ.get("BENDIT_CACHE_DIR"):
        return Path(os.environ["BENDIT_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "bendit"


def database_path(material: dict[str, Any], machine: dict[str, Any]) -> Path:
    """The cache file for this wire and machine: named for the radius and a digest of the
    material and machine settings, so designs with other machine limits do not rebuild (57 s)
    over each other's database."""
    wire = {k: float(material[k]) for k in ("youngs_modulus", "shear_modulus", "radius")}
    named = {"material": wire, "machine": _machine(machine)}
    user = user_definitions()
    if user:  # with user templates, a file apart from the built-ins' (each build replaced the other)
        named["user_templates"] = user
    digest = hashlib.sha256(json.dumps(named, sort_keys=True).encode()).hexdigest()[:8]
    return cache_dir() / f"templates_r{wire['radius'] * 1e6:.0f}um_{digest}.bdb"


@dataclass
class Database:
    settings: dict[str, Any]
    generic_names: list[str]
    generic_params: np.ndarray  # (nG, 3) float64: w, h1, h2 (θ = 0)
    generic_response: np.ndarray  # (nG, 20, 3)
    fabricable: list[tuple[str, dict[str, float], float]]  # (type, values, θ)
    fabricable_response: np.ndarray  # (nI, 20, 3)
    scores: np.ndarray  # (nG, nI) float32
    build_seconds: float = 0.0
    created: str = ""
    solves: int = 0
    unconverged: int = 0
    cpu_seconds: float = 0.0  # process CPU time of the build (all threads)
    path: Path | None = None  # where it is cached; None: built for this run only (cache_problem says why)
    generic_bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    cache_problem: str | None = None

    @property
    def num_generic(self) -> int:
        return len(self.generic_params)

    @property
    def num_fabricable(self) -> int:
        return len(self.fabricable)

    def counts_by_type(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for t, _, _ in self.fabricable:
            counts[t] = counts.get(t, 0) + 1
        return counts


# ---- settings and samples --------------------------------------------------------------------
def _machine(machine: dict[str, Any]) -> dict[str, float]:
    keys = ("template_length", "h_max", "d_min", "alpha_max_deg")
    return {k: float(machine[k]) for k in keys}


def _fabricable(names: list[str] | None) -> list[TemplateDef]:
    return fabricable_templates() if names is None else [get_template(n) for n in names if n != GENERIC_NAME]


def database_settings(material: dict[str, Any], machine: dict[str, Any], generic_levels: tuple[int, ...] | None,
                      max_per_template: int, templates: list[str] | None = None) -> dict[str, Any]:
    from .. import _native  # imported here, as in similarity.py: the template library needs no core

    templates = [get_template(GENERIC_NAME), *_fabricable(templates)]
    definitions = json.dumps([t.definition for t in templates], sort_keys=True)
    return {
        "format": FORMAT_VERSION,
        "mechanics": _native.MECHANICS_REVISION,  # a change of the physics rebuilds the cache
        "material": {"youngs_modulus": float(material["youngs_modulus"]),
                     "shear_modulus": float(material["shear_modulus"]), "radius": float(material["radius"])},
        "machine": _machine(machine),
        "loads": {"deflection": sim.LOAD_DEFLECTION, "directions": sim.LOAD_DIRECTIONS.tolist(),
                  "magnitude_N": sim.load_magnitude(material, float(machine["template_length"]))},
        "segments_per_template": sim.SEGMENTS_PER_TEMPLATE,
        "coil_points_per_turn": COIL_POINTS_PER_TURN,
        "solver": {"tolerance": sim.SOLVER_TOLERANCE, "iterations": sim.SOLVER_ITERATIONS,
                   "convex_beyond_residual": sim.CONVEX_BEYOND_RESIDUAL, "turn_edges": sim.TURN_EDGES},
        "generic_levels": list(generic_levels or [p.levels for p in get_template(GENERIC_NAME).params]),
        "max_per_template": int(max_per_template),
        "templates": [t.name for t in templates],
        "definitions_sha256": hashlib.sha256(definitions.encode()).hexdigest(),
    }


def _grid(template: TemplateDef, machine: dict[str, Any], levels: list[int]) -> list[dict[str, float]]:
    bounds = template.bounds(machine)
    axes = [np.linspace(*bounds[p.name], n) if n > 1 else np.array([(bounds[p.name][0] + bounds[p.name][1]) / 2])
            for p, n in zip(template.params, levels, strict=True)]
    return [dict(zip(template.param_names, map(float, c), strict=True)) for c in itertools.product(*axes)]


def fabricable_samples(machine: dict[str, Any], max_per_template: int, templates: list[str] | None = None,
                       ) -> list[tuple[str, dict[str, float]]]:
    """Uniform grid over each template's declared box (its parameters' ``levels``), kept where
    ``check`` passes, thinned evenly to at most ``max_per_template`` shapes per template (or the
    definition's own ``max_samples``, if smaller)."""
    shapes = []
    for t in _fabricable(templates):
        try:
            grid = _grid(t, machine, [p.levels for p in t.params])
        except TemplateError:  # a user's template is refused; a built-in this machine empties is
            if not is_builtin(t.name):  # left out (T5's s with d_min > 0.45 l), as one whose
                raise  # shapes all fail their checks: never retrieved
            continue
        ok = [v for v in grid if t.is_fabricable(v, machine)]
        cap = min(max_per_template, t.max_samples or max_per_template)
        if len(ok) > cap:
            ok = [ok[i] for i in np.linspace(0, len(ok) - 1, cap).round().astype(int)]
        shapes += [(t.name, v) for v in ok]
    return shapes


# ---- build ---------------------------------------------------------------------------------
class BuildCancelled(RuntimeError):
    """``cancel`` was set while the database was built: nothing was built or cached."""


Job = tuple[str, int, str]  # ("G" generic | "F" fabricable | "T" rotated fabricable, index, end "B" | "A")


@dataclass
class _Plan:
    """The samples a build simulates: the generic grid (only one of each mirror pair, the other
    by symmetry), the fabricable shapes, and the rotations that are not 0 or π."""

    length: float
    generic: list[dict[str, float]]
    gp: np.ndarray  # (nG, 3): w, h1, h2
    canonical: list[int]
    mirror: dict[str, list[int]]  # "R" (h -> -h) and "P" (the other end first) partner of each sample, -1 none
    shapes: list[tuple[str, dict[str, float]]]
    rotated: list[tuple[int, float]]  # (shape k, θ)
    jobs: list[Job]

    def polyline(self, job: Job) -> np.ndarray:
        kind, i, _ = job
        if kind == "G":
            return get_template(GENERIC_NAME).simulation_polyline(self.generic[i], self.length)
        if kind == "F":
            name, values = self.shapes[i]
            return get_template(name).simulation_polyline(values, self.length)
        k, theta = self.rotated[i]
        name, values = self.shapes[k]
        return rotate_about_axis(get_template(name).simulation_polyline(values, self.length), theta)


def _plan(machine: dict[str, Any], settings: dict[str, Any], max_per_template: int) -> _Plan:
    l = float(machine["template_length"])
    generic = _grid(get_template(GENERIC_NAME), machine, settings["generic_levels"])
    gp = np.array([[v["w"], v["h1"], v["h2"]] for v in generic])
    index = {_key(p): i for i, p in enumerate(gp)}
    span = 2 * 0.35 * l  # TG's two bases: the mirror of (w, h1, h2) is (l − 2b − w, h2, h1)

    def partner(p: np.ndarray, kind: str) -> int:
        q = np.array([p[0], -p[1], -p[2]]) if kind == "R" else np.array([l - span - p[0], p[2], p[1]])
        return index.get(_key(q), -1)

    mirror = {kind: [partner(p, kind) for p in gp] for kind in ("R", "P")}
    canonical = [i for i, p in enumerate(gp) if p[1] > 0 or (p[1] == 0 and p[2] >= 0) or mirror["R"][i] < 0]
    shapes = fabricable_samples(machine, max_per_template, settings["templates"][1:])
    if not shapes:
        raise TemplateError(f"no shape of {', '.join(settings['templates'][1:])} passes its checks for "
                            f"this machine (l = {l:g} m): the database would have nothing to retrieve")
    jobs: list[Job] = [("G", i, "B") for i in canonical]
    jobs += [("G", i, "A") for i in range(len(gp)) if mirror["P"][i] < 0]
    jobs += [("F", k, e) for k in range(len(shapes)) for e in ("B", "A")]
    rotated = []
    for k, (name, _) in enumerate(shapes):
        for theta in _thetas(get_template(name)):
            if not (_is_zero(theta) or _is_pi(theta)):
                rotated.append((k, theta))
                jobs += [("T", len(rotated) - 1, e) for e in ("B", "A")]
    return _Plan(l, generic, gp, canonical, mirror, shapes, rotated, jobs)


@dataclass
class _Simulated:
    responses: dict[Job, np.ndarray] = field(default_factory=dict)
    solves: int = 0
    unconverged: int = 0


def _simulate(plan: _Plan, mat: Any, progress: Progress | None, threads: int | None,
              cancel: threading.Event | None) -> _Simulated:
    """Every job's end responses, on a pool of Python threads (the native solver releases the
    GIL), the expensive ones first so that the threads finish together."""
    out, lock = _Simulated(), threading.Lock()

    def run(job: Job) -> None:
        if cancel is not None and cancel.is_set():
            return
        pts = plan.polyline(job)
        response, failures = sim.end_response(pts, plan.length, mat, job[2])
        solves = len(sim.PLANAR_SOLVED) if np.abs(pts[:, 2]).max() < 1e-12 else len(sim.LOAD_DIRECTIONS)
        with lock:
            out.responses[job] = response
            out.solves += solves
            out.unconverged += failures
            count = len(out.responses)
        if progress:
            progress(count, len(plan.jobs))

    order = sorted(plan.jobs, key=lambda j: -len(sim.rod_points(plan.polyline(j), plan.length)))
    if progress:
        progress(0, len(plan.jobs))  # a build takes seconds before its first sample is in
    with ThreadPoolExecutor(max_workers=threads or os.cpu_count() or 2) as pool:
        list(pool.map(run, order))
    if cancel is not None and cancel.is_set():
        raise BuildCancelled("the template database build was cancelled")
    return out


def _generic_responses(plan: _Plan, results: dict[Job, np.ndarray]) -> np.ndarray:
    """(nG, 20, 3): the simulated samples', and their mirror partners' by symmetry."""
    half = len(sim.LOAD_DIRECTIONS)
    g_b = np.full((len(plan.gp), half, 3), np.nan)
    for i in plan.canonical:
        g_b[i] = results[("G", i, "B")]
    for i in range(len(plan.gp)):
        if np.isnan(g_b[i]).all():  # not simulated: its h -> -h mirror was
            g_b[i] = sim.apply(sim.R_MAT, sim.PERM_R, g_b[plan.mirror["R"][i]])
    g_a = np.full_like(g_b, np.nan)
    for i in range(len(plan.gp)):
        j = plan.mirror["P"][i]
        g_a[i] = results[("G", i, "A")] if j < 0 else sim.apply(sim.P_MAT, sim.PERM_P, g_b[j])
    return np.concatenate([g_b, g_a], axis=1)


def _fabricable_responses(plan: _Plan, results: dict[Job, np.ndarray],
                          ) -> tuple[list[tuple[str, dict[str, float], float]], np.ndarray]:
    """Each fabricable sample at each of its rotations (θ = π by symmetry), with its responses."""
    fab, responses = [], []
    for k, (name, values) in enumerate(plan.shapes):
        base = np.vstack([results[("F", k, "B")], results[("F", k, "A")]])
        for theta in _thetas(get_template(name)):
            if _is_zero(theta):
                resp = base
            elif _is_pi(theta):
                resp = sim.apply(sim.R_MAT, sim.PERM_R, base)
            else:
                i = plan.rotated.index((k, theta))
                resp = np.vstack([results[("T", i, "B")], results[("T", i, "A")]])
            fab.append((name, values, float(theta)))
            responses.append(resp)
    return fab, np.array(responses).reshape(-1, sim.NUM_LOADS, 3)


def build_database(material: dict[str, Any], machine: dict[str, Any], progress: Progress | None = None,
                   generic_levels: tuple[int, ...] | None = None,
                   max_per_template: int = DEFAULT_MAX_PER_TEMPLATE, threads: int | None = None,
                   templates: list[str] | None = None, cancel: threading.Event | None = None) -> Database:
    """Simulate every sample and score every pair, at the material's wire radius. BuildCancelled
    once ``cancel`` is set (the samples in hand finish; the others are skipped)."""
    start, cpu_start = time.perf_counter(), time.process_time()
    machine = {**machine, "wire_radius": float(material["radius"])}
    settings = database_settings(material, machine, generic_levels, max_per_template, templates)
    plan = _plan(machine, settings, max_per_template)
    simulated = _simulate(plan, sim.rod_material(material), progress, threads, cancel)
    generic_response = _generic_responses(plan, simulated.responses)
    fab, fabricable_response = _fabricable_responses(plan, simulated.responses)
    scores = sim.score_matrix(generic_response, fabricable_response)
    return Database(settings=settings, generic_names=["w", "h1", "h2"], generic_params=plan.gp,
                    generic_response=generic_response.astype(np.float32), fabricable=fab,
                    fabricable_response=fabricable_response.astype(np.float32), scores=scores,
                    build_seconds=time.perf_counter() - start, created=time.strftime("%Y-%m-%dT%H:%M:%S"),
                    solves=simulated.solves, unconverged=simulated.unconverged,
                    cpu_seconds=time.process_time() - cpu_start,
                    generic_bounds={n: b for n, b in get_template(GENERIC_NAME).bounds(machine).items()})


def rotate_about_axis(points: np.ndarray, theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.asarray(points) @ rot.T


def _thetas(t: TemplateDef) -> list[float]:
    return [float(e({})) for e in t.theta_samples]


def _is_zero(theta: float) -> bool:
    return abs(math.remainder(theta, 2 * math.pi)) < 1e-12


def _is_pi(theta: float) -> bool:
    return abs(abs(math.remainder(theta, 2 * math.pi)) - math.pi) < 1e-12


def _key(p: np.ndarray) -> tuple[int, ...]:
    return tuple(int(round(x * 1e9)) for x in p)  # nanometre grid key


# ---- file I/O -------------------------------------------------------------------------------
class DatabaseError(ValueError):
    """A database file that cannot be read: damaged, truncated, or of another format."""


def save_database(db: Database, path: str | Path) -> None:
    header = {"settings": db.settings,
              "generic": {"names": db.generic_names, "params": db.generic_params.tolist()},
              "fabricable": [[t, v, th] for t, v, th in db.fabricable],
              "build_seconds": db.build_seconds, "created": db.created, "solves": db.solves,
              "unconverged": db.unconverged, "generic_bounds": db.generic_bounds,
              "cpu_seconds": db.cpu_seconds}
    head = json.dumps(header, allow_nan=False).encode()
    body = b"".join([MAGIC, struct.pack("<II", FORMAT_VERSION, len(head)), head,
                     db.generic_response.astype("<f4").tobytes(), db.fabricable_response.astype("<f4").tobytes(),
                     db.scores.astype("<f4").tobytes()])
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(path, body + hashlib.sha256(body).digest())


def read_database(path: str | Path) -> Database:
    data = Path(path).read_bytes()
    if len(data) < 16 + 32 or data[:8] != MAGIC:
        raise DatabaseError(f"{path}: not a Bend-It template database")
    body, digest = data[:-32], data[-32:]
    if hashlib.sha256(body).digest() != digest:
        raise DatabaseError(f"{path}: checksum mismatch (damaged file)")
    version, head_len = struct.unpack("<II", body[8:16])
    if version != FORMAT_VERSION:
        raise DatabaseError(f"{path}: format version {version}, expected {FORMAT_VERSION}")
    try:  # a file whose checksum holds but whose header is not this format's (written by hand)
        return _parsed(json.loads(body[16:16 + head_len]), body, head_len, Path(path))
    except (KeyError, TypeError, AttributeError, ValueError, IndexError) as exc:
        if isinstance(exc, DatabaseError):
            raise
        raise DatabaseError(f"{path}: its header does not parse ({type(exc).__name__}: {exc})") from None


# What `templates info` and the settings comparison read of a header's settings, and their types.
_SETTINGS = {"material": dict, "machine": dict, "loads": dict, "max_per_template": int}


def _parsed(header: dict[str, Any], body: bytes, head_len: int, path: Path) -> Database:
    settings = header["settings"]
    wrong = [k for k, kind in _SETTINGS.items() if not isinstance(settings.get(k), kind)]
    if wrong:
        raise DatabaseError(f"{path}: its settings lack {', '.join(wrong)} or have another type")
    ng, ni = len(header["generic"]["params"]), len(header["fabricable"])
    arrays = np.frombuffer(body, dtype="<f4", offset=16 + head_len)
    sizes = [ng * sim.NUM_LOADS * 3, ni * sim.NUM_LOADS * 3, ng * ni]
    if arrays.size != sum(sizes):
        raise DatabaseError(f"{path}: array sizes do not match the header")
    params = np.array(header["generic"]["params"], float).reshape(-1, 3)
    if not (np.isfinite(arrays).all() and np.isfinite(params).all()):
        raise DatabaseError(f"{path}: responses, scores or sample parameters that are not finite numbers")
    g, f, s = np.split(arrays, np.cumsum(sizes)[:-1])
    return Database(settings=settings, generic_names=header["generic"]["names"],
                    generic_params=params,
                    generic_response=g.reshape(ng, sim.NUM_LOADS, 3).astype(np.float32),
                    fabricable=[(t, {k: float(x) for k, x in v.items()}, float(th))
                                for t, v, th in header["fabricable"]],
                    fabricable_response=f.reshape(ni, sim.NUM_LOADS, 3).astype(np.float32),
                    scores=s.reshape(ng, ni).astype(np.float32), build_seconds=header["build_seconds"],
                    created=header["created"], solves=header["solves"], unconverged=header["unconverged"],
                    cpu_seconds=header.get("cpu_seconds", 0.0), path=Path(path),
                    generic_bounds={k: tuple(b) for k, b in header["generic_bounds"].items()})


def load_database(material: dict[str, Any], machine: dict[str, Any], progress: Progress | None = None, *,
                  path: str | Path | None = None, force: bool = False,
                  generic_levels: tuple[int, ...] | None = None,
                  max_per_template: int = DEFAULT_MAX_PER_TEMPLATE, threads: int | None = None,
                  templates: list[str] | None = None, cancel: threading.Event | None = None) -> Database:
    """The database for this material and machine: read from the cache, or built and cached when
    missing, damaged or built for other settings. ``generic_levels`` (w, h1, h2 levels) and
    ``max_per_template`` set the sample counts, ``templates`` the fabricable types (default: all
    registered; small values for tests); ``cancel`` stops a build (BuildCancelled)."""
    path = Path(path) if path is not None else database_path(material, machine)
    wanted = database_settings(material, machine, generic_levels, max_per_template, templates)
    if not force and path.is_file():
        try:
            db = read_database(path)
        except (DatabaseError, OSError):  # read_database names any header it cannot parse
            db = None
        if db is not None and json.dumps(db.settings, sort_keys=True) == json.dumps(wanted, sort_keys=True):
            return db
    problem = cache_problem(path)  # known before the build, not after its 30 s
    db = build_database(material, machine, progress, generic_levels, max_per_template, threads, templates, cancel)
    if problem is not None:
        db.cache_problem = problem
        return db
    if path.exists() and not os.access(path, os.R_OK):
        path.unlink()  # a new file, not one with the unreadable file's mode (rebuilt every run)
    save_database(db, path)
    db.path = path
    return db


def cache_problem(path: Path) -> str | None:
    """Why the database cannot be cached at ``path``; None if it can."""
    return write_problem(path)


def file_info(path: str | Path) -> dict[str, Any]:
    db = read_database(path)
    return {"path": str(path), "bytes": Path(path).stat().st_size, "settings": db.settings,
            "generic_samples": db.num_generic, "fabricable_samples": db.num_fabricable,
            "fabricable_by_type": db.counts_by_type(), "build_seconds": db.build_seconds,
            "cpu_seconds": db.cpu_seconds,
            "created": db.created, "solves": db.solves, "unconverged": db.unconverged}


