#!/usr/bin/env bash
# One-time set-up of a Debian machine (12 or 13, bare or not) for facegen's tests and tools.
# Idempotent: it installs only what is missing. Needs root (or sudo) for apt. Uses no pip outside
# a virtual environment: Debian's Python is externally managed (PEP 668) and comes without pip.
#  - gcc (when there is no `cc`): the linker cargo calls.
#  - mesa-vulkan-drivers + libvulkan1: lavapipe, a software Vulkan adapter, so the viewer's GPU
#    tests and headless screenshots run without a GPU.
#  - xvfb + xauth: a virtual X display, so the widget example's window opens in tests.
#  - fonts-dejavu-core: DejaVu Sans, the font `facegen plot` lays out figure text with.
#  - nodejs + npm (Debian's, when there is no npm) and gltf-validator (npm, into
#    tools/node_modules): the Khronos glTF validator the export tests use.
#  - numpy + safetensors for Python: a test reads the model file from Python, and the ICT test
#    data is baked with numpy. When `python3` lacks them: Debian's python3-numpy and a virtual
#    environment in target/py over it (python3-venv) with safetensors from PyPI, which Debian 12
#    does not package. The tests find target/py themselves (crates/facegen-testing).
set -euo pipefail
cd "$(dirname "$0")/.."

apt_packages=(mesa-vulkan-drivers libvulkan1 xvfb xauth fonts-dejavu-core ca-certificates)
venv=target/py
python_ok() { "$1" -c "import numpy, safetensors" >/dev/null 2>&1; }
need_venv=false
if ! python_ok python3 && ! python_ok "$venv/bin/python3"; then
  need_venv=true
  apt_packages+=(python3 python3-numpy python3-venv)
fi

missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
command -v cc >/dev/null 2>&1 || missing+=(gcc libc6-dev)
# node + npm (Debian's, when there is none): they run the glTF validator.
command -v npm >/dev/null 2>&1 || missing+=(nodejs npm)
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  echo "setup: installing ${missing[*]}"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
fi

if $need_venv; then
  # Debian's interpreter, whatever python3 comes first on PATH: python3-numpy is installed for it.
  echo "setup: python virtual environment in $venv (Debian's numpy, safetensors from PyPI)"
  rm -rf "$venv"
  /usr/bin/python3 -m venv --system-site-packages "$venv"
  "$venv/bin/python3" -m pip install -q --disable-pip-version-check safetensors
  python_ok "$venv/bin/python3" || { echo "setup: $venv lacks numpy or safetensors" >&2; exit 1; }
fi

if [ -f tools/package.json ] && [ ! -d tools/node_modules/gltf-validator ]; then
  echo "setup: installing npm tools (gltf-validator)"
  (cd tools && npm ci --silent --no-audit --no-fund)
fi

# Silences "XDG_RUNTIME_DIR is invalid" from the Vulkan loader in headless runs.
mkdir -p -m700 /tmp/facegen-xdg
echo "setup: ok"
