#!/usr/bin/env bash
# Reproduces docs/captures.md: capture-like takes baked from the ICT rig (PLY in metres, drifting
# heads, residual expressions, glitch frames, 30/60 fps, withheld cells), trained on as they come,
# and scored against the noise-free twin.
#
# usage: scripts/captures.sh [WORK_DIR]   (default target/captures; needs ../shared and numpy)
# FACEGEN=path/to/facegen picks the binary (default: target/release/facegen, built if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
# numpy: the system's, or the set-up's target/py (never pip into a system Python).
python3 -c "import numpy" 2>/dev/null || PATH="$PWD/target/py/bin:$PATH"
shared=../shared
if [ ! -f "$shared/tools/capture_bake.py" ]; then
  echo "SKIPPED: no $shared/tools/capture_bake.py beside the repository" >&2
  exit 0
fi
work=${1:-target/captures}
facegen=${FACEGEN:-target/release/facegen}
[ -x "$facegen" ] || cargo build --release -p facegen-cli
config=$shared/tools/capture_smiles.json
bake() { [ -f "$work/$1/truth.json" ] || python3 "$shared/tools/capture_bake.py" "$config" "$work/$1" "${@:2}"; }
bake ply --format ply --units m     # what facegen trains on
bake npy --format npy --units cm    # the same noisy takes, for the mean baseline
bake clean --format npy --units cm --clean

# The training folder: every take except the withheld cells (hard links, no copy).
python3 - "$work" <<'EOF'
import json, os, pathlib, shutil, sys
work = pathlib.Path(sys.argv[1])
truth = json.loads((work / "ply/truth.json").read_text())
for name, drop in [("train", set()), ("train_4p", {"S", "U"})]:
    out = work / name
    shutil.rmtree(out, ignore_errors=True)
    for s in truth["sequences"]:
        if s["withheld"] or s["person"] in drop:
            continue
        src = work / "ply" / s["person"] / s["expression"]
        dst = out / s["person"] / s["expression"]
        dst.mkdir(parents=True)
        for f in src.iterdir():
            os.link(f, dst / f.name)
EOF

echo "== facegen train $work/train --units m"
/usr/bin/time -v "$facegen" train "$work/train" --units m -o "$work/train.facegen" 2> "$work/train.time"
grep -E "Maximum resident|Elapsed" "$work/train.time"
python3 scripts/capture_check.py "$work/train.facegen" "$work/clean" --facegen "$facegen" --noisy "$work/npy"

echo "== persons S and U left out of training"
"$facegen" train "$work/train_4p" --units m -o "$work/train_4p.facegen" > /dev/null
for style in offset habit; do
  echo "-- add-person --style $style"
  python3 scripts/capture_check.py "$work/train_4p.facegen" "$work/clean" --facegen "$facegen" \
    --noisy "$work/npy" --held-out S,U --takes "$work/ply" --persons none --style "$style"
done
