#!/usr/bin/env bash
# glTF export, measured: trains a model, exports a fixed mix, an expression transition and a
# geometry transition (100 frames, with head motion) as .glb, .gltf and .npy, then
#   - prints the file sizes,
#   - runs the Khronos glTF-Validator on every glb / gltf (tools/validate-gltf.mjs),
#   - plays every glb in three.js (headless Chromium) and, when Blender is installed, in Blender,
#     and prints the largest vertex distance from the npy export at each keyframe,
#   - renders the expression transition in three.js to assets/screenshots/gltf-<name>.png.
#
# Usage: tools/gltf-report.sh [DATASET [NAME]]
#   DATASET: a dataset folder (default: the built-in demo data, written with `facegen demo-data`)
#   NAME: names the screenshot (default: demo, or the dataset folder's name)
# The style is the model's first person; the geometry moves to its second; the expression moves
# from soft_affection (or the model's first expression) to devious_smirk (or its last).
#
# Needs: cargo, node (tools/ and tools/render npm packages: installed here with `npm ci`),
# chromium (Debian: apt-get install chromium); optional: blender (apt-get install blender
# python3-numpy). For documentation and measurements only; the tests do not need chromium or
# Blender.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

cargo build --release -q -p facegen-cli
facegen=$repo/target/release/facegen
[ -d tools/node_modules/gltf-validator ] || (cd tools && npm ci --silent --no-audit --no-fund)
[ -d tools/render/node_modules/three ] || (cd tools/render && npm ci --silent --no-audit --no-fund)

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
if [ $# -ge 1 ]; then
  data=$1
  name=${2:-$(basename "$data")}
else
  data=$work/data
  name=demo
  "$facegen" demo-data "$data" >/dev/null
fi
echo "== train: facegen train $data"
"$facegen" train "$data" -o "$work/model.facegen" | tail -n 1

# Names from the model.
info=$("$facegen" info "$work/model.facegen" --json)
pick() { node -e "const m = JSON.parse(process.argv[1]); $1" "$info"; }
person=$(pick 'console.log(m.persons[0])')
other=$(pick 'console.log(m.persons[1] ?? m.persons[0])')
from=$(pick 'const e = m.expressions; console.log(e.includes("soft_affection") ? "soft_affection" : e[0])')
to=$(pick 'const e = m.expressions; console.log(e.includes("devious_smirk") ? "devious_smirk" : e[e.length - 1])')
base=(--style "$person=1" --expression "$from=1" --frames 100 --fps 30)
declare -A extra=(
  [fixed]=""
  [expression_transition]="--to-expression $to=1"
  [geometry_transition]="--to-geometry $other=1"
)

echo "== export: ${base[*]} (+ --to-expression $to=1 / --to-geometry $other=1)"
for case in fixed expression_transition geometry_transition; do
  for ext in glb gltf npy; do
    # shellcheck disable=SC2086
    "$facegen" export "$work/model.facegen" "${base[@]}" ${extra[$case]} -o "$work/$case.$ext" >/dev/null
  done
  printf '%-24s glb %9d bytes   gltf %9d bytes   npy %9d bytes\n' "$case" \
    "$(stat -c %s "$work/$case.glb")" "$(stat -c %s "$work/$case.gltf")" "$(stat -c %s "$work/$case.npy")"
done

echo "== Khronos glTF-Validator"
(cd "$work" && node "$repo/tools/validate-gltf.mjs" ./*.glb ./*.gltf)

echo "== three.js playback vs npy (every keyframe)"
mkdir -p assets/screenshots
for case in fixed expression_transition geometry_transition; do
  shot=$work/$case.png
  [ "$case" = expression_transition ] && shot=$repo/assets/screenshots/gltf-$name.png
  zoom=(--zoom 1 --aim 0.5)
  [ "$name" != demo ] && zoom=(--zoom 1.8 --aim 0.6)
  node tools/render/render-gltf.mjs "$work/$case.glb" "$shot" --frames 5 --size 300x360 --yaw 15 "${zoom[@]}" \
    --compare "$work/$case.npy" | sed "s|$work/||g; s|$repo/||g"
done

if command -v blender >/dev/null; then
  echo "== Blender playback vs npy (every keyframe)"
  for case in fixed expression_transition geometry_transition; do
    blender -b --python tools/blender/playback.py -- "$work/$case.glb" "$work/$case.npy" 30 2>&1 \
      | grep -E "shape keys|largest|rror" | sed "s|$work/||g"
  done
else
  echo "== Blender: not installed, skipped (apt-get install blender python3-numpy)"
fi
