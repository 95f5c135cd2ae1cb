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

# The main job on a bundled example. Exit 1 is spec-v1's "did not converge, result written and
# marked" (a stage that used its whole iteration budget: status max_iterations), a design all
# the same; anything else, or a result marked failed, fails the install.
mkdir -p artifacts
rm -f artifacts/finger_result.json  # the check below must read this run's result
status=0
"$py" -m bendit design tests/data/finger.json -o artifacts/finger_result.json || status=$?
[ "$status" -le 1 ]
"$py" -c 'import json, sys; r = json.load(open(sys.argv[1])); sys.exit(r["status"] == "failed")' \
  artifacts/finger_result.json
