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
cp -f "$build"/native/_native*.so "$root/addon/bendit/"
