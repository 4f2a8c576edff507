#!/usr/bin/env bash
# Bakes the ICT-FaceKit smile data (4 persons x 3 smiles, 11,248 vertices; needs ../shared, or
# the folder FACEGEN_SHARED names, and python3 with numpy) into target/bench-data once, then runs
# the training benchmark, which prints each stage beside a numpy implementation of the same
# stages (benches/baseline_train.py) measured in the same run. The benchmark writes the
# same frames once more as binary and ascii PLY (target/bench-data/ict_ply*) and times reading
# them; FACEGEN_BENCH_CAPTURE=DIR also times a PLY dataset baked by capture_bake.py.
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${FACEGEN_SHARED:-../shared} # as crates/facegen-testing finds it
out=target/bench-data
if [ ! -d "$out/ict_npy" ] || [ ! -d "$out/ict_obj" ]; then
  [ -f "$shared/tools/ict_bake.py" ] || { echo "SKIPPED: $shared/tools/ict_bake.py not found (the ICT data lives in ../shared)"; exit 0; }
  # numpy: the python3 on PATH, else the virtual environment scripts/setup.sh makes (no pip here:
  # Debian's Python is externally managed).
  python3 -c "import numpy" 2>/dev/null || [ -x target/py/bin/python3 ] || scripts/setup.sh
  python3 -c "import numpy" 2>/dev/null || PATH="$PWD/target/py/bin:$PATH"
  mkdir -p "$out"
  [ -d "$out/ict_npy" ] || python3 "$shared/tools/ict_bake.py" "$shared/tools/ict_smiles.json" "$out/ict_npy" --format npy >/dev/null
  [ -d "$out/ict_obj" ] || python3 "$shared/tools/ict_bake.py" "$shared/tools/ict_smiles.json" "$out/ict_obj" --format obj >/dev/null
fi
cargo bench -p facegen-core --bench train
