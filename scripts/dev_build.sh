#!/usr/bin/env bash
# Developer build: native tests + the Python module placed next to the sources (addon/bendit),
# so PYTHONPATH=addon works without reinstalling. Incremental.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build="$root/build/dev"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBENDIT_PYTHON=ON \
  -DBENDIT_TESTS=ON -DBENDIT_BENCH=ON -DPython_EXECUTABLE="$(command -v python3)" \
  -Dpybind11_DIR="$(python3 -m pybind11 --cmakedir)" >/dev/null
cmake --build "$build" -j2
# Replace atomically: overwriting a loaded module in place crashes the processes using it.
for so in "$build"/native/_native*.so; do
  cp -f "$so" "$root/addon/bendit/.$(basename "$so").tmp"
  mv -f "$root/addon/bendit/.$(basename "$so").tmp" "$root/addon/bendit/$(basename "$so")"
done
