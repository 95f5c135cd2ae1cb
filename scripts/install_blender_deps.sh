#!/usr/bin/env bash
# Install what the Blender tests need (idempotent): X/GL libraries for the bpy wheel, Xvfb,
# ImageMagick and Debian's blender for the real-window test, and bpy from PyPI.
# BPY_VERSION overrides the wheel version (default 5.0.1; 4.5.x also supported); PYTHON
# picks the interpreter the wheel goes into (default python3, as scripts/install.sh).
set -euo pipefail
py=${PYTHON:-python3}
pkgs=(libxrender1 libsm6 libxi6 libxxf86vm1 libxfixes3 libgl1 libxkbcommon0 xvfb imagemagick blender)
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" > /dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""; [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}"
fi
want=${BPY_VERSION:-5.0.1}
have=$("$py" -c "import importlib.metadata as m; print(m.version('bpy'))" 2>/dev/null || true)
[ "$have" = "$want" ] || "$py" -m pip install -q "bpy==$want"
