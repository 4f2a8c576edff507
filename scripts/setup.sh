#!/usr/bin/env bash
# One-time set-up of a fresh Debian machine for facegen's tests and tools. Idempotent: it
# installs only what is missing. Needs root (or sudo) for apt.
#  - mesa-vulkan-drivers + libvulkan1: lavapipe, a software Vulkan adapter, so the viewer's GPU
#    tests and headless screenshots run without a GPU.
#  - fonts-dejavu-core: DejaVu Sans, the font `facegen plot` lays out figure text with.
#  - gltf-validator (npm, into tools/node_modules): the Khronos glTF validator the export tests use.
#  - numpy, safetensors (pip): a test reads the model file from Python.
set -euo pipefail
cd "$(dirname "$0")/.."

apt_packages=(mesa-vulkan-drivers libvulkan1 fonts-dejavu-core)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
# node + npm (Debian's, when there is none): they run the glTF validator.
command -v npm >/dev/null 2>&1 || missing+=(nodejs npm)
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  echo "setup: installing ${missing[*]}"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# numpy + safetensors: a test reads the model file from Python, as users will.
if ! python3 -c "import numpy, safetensors" >/dev/null 2>&1; then
  echo "setup: installing python packages (numpy, safetensors)"
  python3 -m pip install -q numpy safetensors
fi

if [ -f tools/package.json ] && [ ! -d tools/node_modules/gltf-validator ]; then
  echo "setup: installing npm tools (gltf-validator)"
  (cd tools && npm ci --silent --no-audit --no-fund)
fi

# Silences "XDG_RUNTIME_DIR is invalid" from the Vulkan loader in headless runs.
mkdir -p -m700 /tmp/facegen-xdg
echo "setup: ok"
