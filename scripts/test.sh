#!/usr/bin/env bash
# Every test: the C++ suite (ctest) and the Python suite (pytest, with real bpy where installed).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
py=${PYTHON:-python3}
ctest --test-dir build/native --output-on-failure -j2
"$py" -m ruff check addon tests scripts
"$py" -m pytest -q tests "$@"
