#!/usr/bin/env bash
# Rig output, measured (docs/rigs.md): on the ICT smiles (ground_truth.json holds the rig weights
# every take was baked with),
#   - trains a model (--units cm) and exports every training cell through the ICT rig, comparing
#     the fitted weights with the truth (scripts/rig_check.py), with a figure of one take's curves;
#   - writes one take as Live Link Face CSV (prints its header and first rows);
#   - writes a transition as the rig's glb, validates it, plays it in three.js (headless
#     Chromium) and in Blender 3.4 against the rig evaluated here from the JSON export's weights
#     and head poses, and renders it in both;
#   - exports the transition as the model's own glb, exact and with --max-targets 8, and prints
#     the shading error with and without normal deltas.
#
# Usage: tools/rig-report.sh [WORK_DIR]   (default target/rig-report)
# Needs ../shared, numpy, node (tools/ and tools/render npm packages: installed with npm ci),
# chromium, and for the figure matplotlib (RIG_PYTHON names an interpreter that has it);
# optional: blender (apt-get install blender python3-numpy). FACEGEN picks the binary (default
# target/release/facegen, built if missing). For documentation only: the tests need none of it.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
work=${1:-target/rig-report}
mkdir -p "$work"
facegen=${FACEGEN:-target/release/facegen}
[ -x "$facegen" ] || cargo build --release -q -p facegen-cli
python=${RIG_PYTHON:-python3}
rig=../shared/data/ict-face
data=${ICT_NPY:-target/bench-data/ict_npy}
[ -f "$data/ground_truth.json" ] || python3 ../shared/tools/ict_bake.py ../shared/tools/ict_smiles.json "$data" --format npy >/dev/null
[ -d tools/node_modules/gltf-validator ] || (cd tools && npm ci --silent --no-audit --no-fund)
[ -d tools/render/node_modules/three ] || (cd tools/render && npm ci --silent --no-audit --no-fund)

echo "== facegen train $data --units cm"
"$facegen" train "$data" --units cm -o "$work/ict.facegen" | tail -n 1
echo "== every training cell through the rig, against ground_truth.json"
plot=()
"$python" -c "import matplotlib" 2>/dev/null && plot=(--plot docs/images/rig-curves.png)
"$python" scripts/rig_check.py "$facegen" "$work/ict.facegen" "$rig" "$data" "$work/cells" "${plot[@]}"

mix=(--style M=1 --expression soft_affection=1)
echo "== Live Link Face CSV: facegen export ${mix[*]} --rig $rig -o take.csv"
"$facegen" export "$work/ict.facegen" "${mix[@]}" --rig "$rig" -o "$work/take.csv" | tail -n 1
head -n 3 "$work/take.csv" | cut -c 1-400

tr=("${mix[@]}" --to-expression devious_smirk=1 --frames 100 --fps 30)
echo "== rig glb: facegen export ${tr[*]} --rig $rig -o rig.glb (and .json)"
"$facegen" export "$work/ict.facegen" "${tr[@]}" --rig "$rig" -o "$work/rig.glb" | tail -n 2
"$facegen" export "$work/ict.facegen" "${tr[@]}" --rig "$rig" -o "$work/rig.json" >/dev/null
node tools/validate-gltf.mjs "$work/rig.glb"
# The rig evaluated from the JSON's weights and head poses (rig frame, cm), in metres.
python3 - "$rig" "$work/rig.json" "$work/rig_reference.npy" <<'PY'
import json, sys, numpy as np
rig, doc, out = sys.argv[1], json.load(open(sys.argv[2])), sys.argv[3]
neutral = np.array([[float(x) for x in l.split()[1:4]] for l in open(f"{rig}/neutral.obj") if l.startswith("v ")])
shapes = np.load(f"{rig}/expressions.npy").astype(np.float64)
frames = []
for w, h in zip(doc["weights"], doc["head"]):
    x, y, z, s = h["rotation"]
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * s), 2 * (x * z + y * s)],
                  [2 * (x * y + z * s), 1 - 2 * (x * x + z * z), 2 * (y * z - x * s)],
                  [2 * (x * z - y * s), 2 * (y * z + x * s), 1 - 2 * (x * x + y * y)]])
    local = neutral + np.tensordot(np.array(w), shapes, axes=1)
    frames.append((local @ r.T + np.array(h["translation"])) * 0.01)
np.save(out, np.array(frames, dtype=np.float32))
print(f"reference: {len(frames)} frames of the rig from {sys.argv[2]}, in metres")
PY
echo "== three.js r187 plays rig.glb"
node tools/render/render-gltf.mjs "$work/rig.glb" docs/images/rig-threejs.png --frames 3 --zoom 1.6 --aim 0.62 --compare "$work/rig_reference.npy"
if command -v blender >/dev/null; then
  echo "== Blender 3.4 plays rig.glb"
  blender -b --python tools/blender/playback.py -- "$work/rig.glb" "$work/rig_reference.npy" 30 2>/dev/null | grep -E "vertices|largest"
  blender -b --python tools/blender/rig_render.py -- "$work/rig.glb" "$rig/expressions.txt" 50 docs/images/rig-blender.png 30 2>/dev/null | grep -E "shape keys|frame 50|wrote"
else
  echo "SKIPPED: no blender"
fi

echo "== the model's own glb: exact, and with --max-targets 8"
"$facegen" export "$work/ict.facegen" "${tr[@]}" -o "$work/exact.glb"
"$facegen" export "$work/ict.facegen" "${tr[@]}" --no-normals -o "$work/plain.glb"
"$facegen" export "$work/ict.facegen" "${tr[@]}" --max-targets 8 -o "$work/eight.glb"
"$facegen" export "$work/ict.facegen" "${tr[@]}" --format npy -o "$work/exact.npy" >/dev/null
node tools/validate-gltf.mjs "$work/exact.glb" "$work/eight.glb"
