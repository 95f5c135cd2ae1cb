"""``python -m bendit templates build|info``: the template similarity database (docs/templates.md)."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from collections.abc import Iterator
from typing import Any

from ..spec import machine_defaults
from .common import ProgressLine, load_or_report, thread_count

SPRING_STEEL = {"youngs_modulus": 209e9, "shear_modulus": 80e9, "yield_strength": 1.6e9, "density": 7850.0}
# Wire radii (mm) a desktop bender takes, with room; outside, the number is taken for a slip of
# units (metres for millimetres, a diameter) rather than built into a database nobody can use.
RADIUS_RANGE_MM = (0.05, 10.0)


def radius_mm(text: str) -> float:
    """``--radius``: a wire radius in millimetres within RADIUS_RANGE_MM."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (the wire radius in mm)") from None
    lo, hi = RADIUS_RANGE_MM
    if not lo <= value <= hi:  # also NaN
        raise argparse.ArgumentTypeError(
            f"{text} mm is outside {lo:g}-{hi:g} mm: the radius is in millimetres (r = 0.5 mm is --radius 0.5)")
    return value


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser("templates", help="build or describe the template similarity database",
                                   description="Manage the cached template similarity database "
                                   "(one per wire radius; spring steel, the paper's machine limits).")
    sub = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    build = sub.add_parser("build", help="build the database (skipped if a valid one is cached)")
    info = sub.add_parser("info", help="print the cached database's path, settings, counts and build time")
    for p in (build, info):
        wire = p.add_mutually_exclusive_group()
        wire.add_argument("--radius", type=radius_mm, default=0.5, help="wire radius in mm (default 0.5)")
        wire.add_argument("--spec", metavar="SPEC.json",
                          help="the database a design of this spec uses: its material, machine and "
                               "options.user_templates (SI, as in the spec)")
        p.add_argument("--templates", metavar="JSON", action="append", default=[],
                       help="also load user templates from this file (repeatable)")
    build.add_argument("--force", action="store_true", help="rebuild even if a valid database is cached")
    build.add_argument("--threads", type=thread_count, default=None, help="solver threads (default: all cores)")
    build.add_argument("--quiet", action="store_true", help="no progress on stderr")
    info.add_argument("--json", action="store_true", help="print the information as JSON")
    build.set_defaults(func=run_build)
    info.set_defaults(func=run_info)


def settings_for(radius_mm: float) -> tuple[dict[str, Any], dict[str, float]]:
    radius = radius_mm / 1000
    return {**SPRING_STEEL, "radius": radius}, machine_defaults(radius)


@contextlib.contextmanager
def _settings(args: argparse.Namespace) -> Iterator[tuple[dict[str, Any], dict[str, Any]] | None]:
    """The material and machine asked for, with a spec's user templates registered inside the
    block (as a design registers them); None (its problems printed) for a spec that is not valid."""
    from ..core.template_stages import template_machine
    from ..templates.library import templates_registered

    if args.spec is None:
        yield settings_for(args.radius)
        return
    spec = load_or_report(args.spec)
    if spec is None:
        yield None
        return
    with templates_registered(spec["options"]["user_templates"]):
        yield spec["material"], template_machine(spec)


def _load_user(paths: list[str]) -> bool:
    """Register the user template files; False (the problem printed) if one cannot be used."""
    from ..templates import load_user_templates
    from ..templates.definition import TemplateError

    seen: dict[str, str] = {}  # template name -> the file that defined it
    for path in paths:
        try:
            for template in load_user_templates(path, replace=True):
                if template.name in seen:
                    raise TemplateError(f"template {template.name} is also defined in {seen[template.name]}")
                seen[template.name] = path
        except OSError as exc:
            print(f"{path}: cannot read it ({exc.strerror or exc})", file=sys.stderr)
            return False
        except (TemplateError, ValueError) as exc:  # json.JSONDecodeError is a ValueError
            print(f"{path}: {exc}", file=sys.stderr)
            return False
    return True


def run_build(args: argparse.Namespace) -> int:

    if not _load_user(args.templates):
        return 2
    with _settings(args) as settings:
        return 2 if settings is None else _build(args, *settings)


def _build(args: argparse.Namespace, material: dict[str, Any], machine: dict[str, Any]) -> int:
    from ..templates.database import cache_problem, database_path, load_database
    from ..templates.definition import TemplateError

    problem = cache_problem(database_path(material, machine))
    if problem is not None:  # said before the build, not after it
        print(f"cannot cache the database: {problem} (set BENDIT_CACHE_DIR to a writable directory)",
              file=sys.stderr)
        return 1
    last, line = [0.0], ProgressLine("simulating templates:")

    def progress(done: int, total: int) -> None:
        now = time.monotonic()
        if not args.quiet and (now - last[0] > 1 or done == total):
            last[0] = now
            line(done, total)

    start = time.perf_counter()
    try:
        db = load_database(material, machine, progress=progress, force=args.force, threads=args.threads)
    except TemplateError as exc:  # a user template's box that is empty for this radius's machine
        line.end()
        print(f"cannot build the database: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, SystemExit):  # "interrupted" or "terminated" on a line of its own
        line.end()
        raise
    took = time.perf_counter() - start
    print(f"{db.path}: {db.num_generic} generic, {db.num_fabricable} fabricable samples; "
          f"built in {db.build_seconds:.1f} s ({'cached' if took < 0.5 * db.build_seconds else 'new'})")
    counts = db.counts_by_type()
    for name in db.settings["templates"][1:]:  # [0] is the generic template
        if not counts.get(name):
            print(f"template {name}: no shape in its box passes its checks for this machine (or the "
                  "machine empties the box); it is never retrieved", file=sys.stderr)
    return 0


def run_info(args: argparse.Namespace) -> int:

    if not _load_user(args.templates):
        return 2
    with _settings(args) as settings:
        return 2 if settings is None else _info(args, *settings)


def _info(args: argparse.Namespace, material: dict[str, Any], machine: dict[str, Any]) -> int:
    from ..templates.database import DatabaseError, database_path, database_settings, file_info

    path = database_path(material, machine)
    if not path.exists():
        wire = f"--spec {args.spec}" if args.spec else f"--radius {args.radius}"
        print(f"{path}: no database yet (run: python -m bendit templates build {wire})", file=sys.stderr)
        return 1
    try:
        info = file_info(path)
    except DatabaseError as exc:
        print(f"{exc} (run: python -m bendit templates build --force)", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"{path}: cannot read it ({exc.strerror or exc})", file=sys.stderr)
        return 1
    except (ValueError, KeyError, TypeError) as exc:  # a header that checks out but does not parse
        print(f"{path}: not a usable database ({exc}) (run: python -m bendit templates build --force)",
              file=sys.stderr)
        return 1
    wanted = database_settings(material, machine, None, info["settings"]["max_per_template"])
    info["current"] = json.dumps(wanted, sort_keys=True) == json.dumps(info["settings"], sort_keys=True)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    try:
        _print_info(info)
    except (KeyError, TypeError) as exc:  # settings of another version's layout
        print(f"{path}: its settings are not this version's ({exc}) (run: python -m bendit templates build "
              "--force)", file=sys.stderr)
        return 1
    return 0


def _print_info(info: dict[str, Any]) -> None:
    s = info["settings"]
    print(f"path: {info['path']} ({info['bytes'] / 1e6:.2f} MB)")
    print(f"wire radius {s['material']['radius'] * 1e3:g} mm, E {s['material']['youngs_modulus'] / 1e9:g} GPa, "
          f"G {s['material']['shear_modulus'] / 1e9:g} GPa")
    m = s["machine"]
    print(f"machine: l {m['template_length'] * 1e3:g} mm, h_max {m['h_max'] * 1e3:g} mm, "
          f"d_min {m['d_min'] * 1e3:g} mm, alpha_max {m['alpha_max_deg']:g} deg")
    print(f"loads: {len(s['loads']['directions'])} directions x 2 ends, {s['loads']['magnitude_N']:.3g} N")
    print(f"samples: {info['generic_samples']} generic, {info['fabricable_samples']} fabricable "
          + ", ".join(f"{k} {v}" for k, v in info["fabricable_by_type"].items()))
    print(f"built {info['created']} in {info['build_seconds']:.1f} s ({info['cpu_seconds']:.0f} CPU s); "
          f"{info['solves']} solves, "
          f"{info['unconverged']} unconverged")
    print("settings: " + ("current" if info["current"] else "outdated (build will rebuild)"))
