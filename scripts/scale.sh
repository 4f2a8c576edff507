#!/usr/bin/env bash
# Issue 10's measurements (docs/scale.md): bakes FaMoS-size data once (95 persons x 28 types on
# the ICT rig, 11,248 vertices, at least 24 GB of float32 frames; needs ../shared), then trains on
# the first 12, 24, 48 and all 95 persons (about 1/8, 1/4, 1/2 and the whole), each under
# /usr/bin/time -v with default options and the page cache dropped first (as root), and prints
# the table (scripts/scale_table.py).
# usage: [TRAIN_OPTS="--coefficient-rank 200"] [FACEGEN_BIN=...] scripts/scale.sh [DATA_DIR] [RUNS_DIR] [PERSONS...]
#        (defaults /tmp/famos /tmp/famos-runs 12 24 48 95; TRAIN_OPTS: more `facegen train` options)
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:-/tmp/famos}
runs=${2:-/tmp/famos-runs}
shift 2 2>/dev/null || shift $#
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(12 24 48 95)
rig=../shared/data/ict-face
[ -d "$rig" ] || { echo "SKIPPED: $rig not found (the ICT rig lives in ../shared)"; exit 0; }
# FACEGEN_BIN: a facegen binary to run instead of building target/release/facegen (a copy keeps
# a long run's binary fixed while the tree changes).
if [ -n "${FACEGEN_BIN:-}" ]; then
  fg=$FACEGEN_BIN
else
  cargo build --release -p facegen-cli
  fg=$PWD/target/release/facegen
fi
mkdir -p "$runs"
if [ ! -f "$data/truth.json" ]; then
  /usr/bin/time -v "$fg" demo-data --rig "$rig" --persons 95 --expressions 28 --seconds 2.2 \
    --fps 30 --seed 1 "$data" > "$runs/generate.log" 2> "$runs/generate.time"
  tail -3 "$runs/generate.log"
fi
for n in "${sizes[@]}"; do
  sub=$runs/d$n
  rm -rf "$sub" && mkdir -p "$sub"
  for f in "$data"/*; do
    [ -d "$f" ] || ln -s "$f" "$sub/"
  done
  ls -d "$data"/*/ | head -n "$n" | while read -r p; do ln -s "${p%/}" "$sub/"; done
  # Every size reads its takes from disk, as the whole data (larger than this machine's memory)
  # must: the smaller subsets would otherwise come from the page cache of the run before.
  if sync && echo 3 2>/dev/null > /proc/sys/vm/drop_caches; then
    cache="page cache dropped"
  else
    cache="page cache NOT dropped (needs root): smaller sizes may read from memory"
  fi
  echo "training on $n persons ($(du -sLh "$sub" | cut -f1)); $cache"
  # shellcheck disable=SC2086
  /usr/bin/time -v "$fg" train "$sub" -o "$runs/m$n.facegen" --json ${TRAIN_OPTS:-} \
    > "$runs/train$n.json" 2> "$runs/train$n.time"
  /usr/bin/time -v "$fg" info "$runs/m$n.facegen" > /dev/null 2> "$runs/info$n.time"
done
python3 scripts/scale_table.py "$runs" "${sizes[@]}"
