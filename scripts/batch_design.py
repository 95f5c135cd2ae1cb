#!/usr/bin/env python3
"""Headless workflow on blend_examples/finger.blend: spec, design, results, exports, checks.

Usage: python scripts/batch_design.py [OUT_DIR] [--stages material,...] with bendit installed
(``pip install .``; ``PYTHONPATH=addon`` runs a dev build instead), or
``blender -b --python-use-system-env --python scripts/batch_design.py -- OUT_DIR``.
Exits non-zero when an output is missing or the design did not reach the targets.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import bendit
import bpy
from bendit import blender as bb

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default=str(ROOT / "artifacts" / "batch_finger"))
    parser.add_argument("--stages", default="material,generic,fabricable")
    parser.add_argument("--servo", choices=("require", "skip"), default="require",
                        help="skip: no servo trajectory (a build without bendit.tracking)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bendit.register()
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "blend_examples" / "finger.blend"))
    scene = bpy.context.scene
    bb.save_spec(scene, str(out / "spec.json"))
    result = bb.design(scene, stages=args.stages.split(","))
    (out / "result.json").write_text(json.dumps(result, indent=1))
    bb.apply_result(scene, result)
    programs = bb.export_bend_program(scene, str(out / "bend"), "lra")
    problems = []
    if args.servo == "require":
        try:
            programs.append(bb.export_servo(scene, str(out / "servo.csv")))
        except RuntimeError as exc:
            problems.append(f"no servo trajectory written: {exc}")
    bpy.ops.wm.save_as_mainfile(filepath=str(out / "finger_designed.blend"))
    if not programs:
        problems.append("no bend program written")
    if not any(ob.bendit.result_of for ob in scene.objects):
        problems.append("no wire written back")
    print(f"status {result['status']}, max error {result['summary'].get('error_max')}, "
          f"files: {', '.join(programs)}")
    for problem in problems:
        print(problem, file=sys.stderr)
    return 1 if problems or result["status"] == "failed" else 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    raise SystemExit(main(argv))
