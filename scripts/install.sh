#!/usr/bin/env bash
# One command for a fresh Debian 12 machine with Python 3.11: system packages, Python
# packages, the native build, then the main job on a bundled example. Idempotent.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
py=${PYTHON:-python3}

apt_packages=(libeigen3-dev libnlopt-cxx-dev libgtest-dev libbenchmark-dev ninja-build cmake g++)
missing=()
for p in "${apt_packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""; [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}"
fi

"$py" -m pip install -q --upgrade "scikit-build-core>=0.10" "pybind11>=2.12"
"$py" -m pip install -q ".[test]"
PYTHON="$py" bash scripts/install_blender_deps.sh  # bpy wheel, X/GL libs, Xvfb, Debian blender

# The C++ test suite and benchmarks (same CMake project, without Python).
cmake -S . -B build/native -G Ninja -DCMAKE_BUILD_TYPE=Release -DBENDIT_PYTHON=OFF >/dev/null
cmake --build build/native -j"$(nproc)"

# The main job on a bundled example.
mkdir -p artifacts
"$py" -m bendit design tests/data/finger.json -o artifacts/finger_result.json
