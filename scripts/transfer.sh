#!/usr/bin/env bash
# Reproduces docs/style-transfer.md: capture-like takes of 10 persons x 6 types baked from the ICT
# rig (persons drawn by scripts/transfer_config.py), persons P08 and P09 held out of training
# together, each predicted from one take (and from k takes: --curve), for each style estimate;
# then the ICT smiles' leave-one-person-out for each estimate.
#
# usage: scripts/transfer.sh [WORK_DIR]   (default target/transfer; needs ../shared and numpy)
# FACEGEN=path/to/facegen picks the binary (default: target/release/facegen, built if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -c "import numpy" 2>/dev/null || PATH="$PWD/target/py/bin:$PATH"
shared=../shared
if [ ! -f "$shared/tools/capture_bake.py" ]; then
  echo "SKIPPED: no $shared/tools/capture_bake.py beside the repository" >&2
  exit 0
fi
work=${1:-target/transfer}
facegen=${FACEGEN:-target/release/facegen}
[ -x "$facegen" ] || cargo build --release -p facegen-cli
mkdir -p "$work"
python3 scripts/transfer_config.py "$work/transfer.json"
[ -f "$work/npy/truth.json" ] || python3 "$shared/tools/capture_bake.py" "$work/transfer.json" "$work/npy" --format npy
# The capture's units and frame rates, as a user states them (the bake's truth.json has the rates).
python3 - "$work/npy" <<'PY'
import json, pathlib, sys
data = pathlib.Path(sys.argv[1])
rates = {s["person"]: s["fps"] for s in json.loads((data / "truth.json").read_text())["sequences"]}
toml = 'units = "cm"\n' + "".join(f"\n[person.{p}]\nfps = {f}\n" for p, f in sorted(rates.items()))
(data / "dataset.toml").write_text(toml)
PY

for style in offset habit convex span; do
  echo "== crossval $work/npy --hold-out P08,P09 --together --style $style --curve"
  "$facegen" crossval "$work/npy" --hold-out P08,P09 --together --style "$style" --curve 2>/dev/null
done

ict=${ICT_NPY:-target/bench-data/ict_npy}
if [ -f "$ict/topology.obj" ]; then
  for style in offset habit convex span; do
    echo "== crossval $ict --style $style (ICT smiles, each person held out in turn)"
    "$facegen" crossval "$ict" --style "$style" 2>/dev/null | tail -12
  done
else
  echo "SKIPPED: no ICT smiles at $ict (cargo test bakes them, or set ICT_NPY)"
fi
