#!/usr/bin/env bash
# Missing cells on capture-like data (docs/missing-cells.md): bakes ../shared/tools/capture_smiles.json
# as npy in cm (6 persons x 4 types, 30 / 60 fps), trains on the folder without the 3 withheld
# cells that truth.json lists, then leave-one-cell-out (`crossval --cells`) over the 21 observed
# cells, and the 3 withheld cells held out together from the full bake (a model that misses
# exactly them, scored against their real takes). Prints the tables; errors are in the data's
# units (cm: x 10 for mm). BAKE=DIR reuses a bake made by the same command; FACEGEN=path picks the
# binary (default: a release build).
set -euo pipefail
cd "$(dirname "$0")/.."
# numpy: the system's, or the set-up's target/py (never pip into a system Python).
python3 -c "import numpy" 2>/dev/null || PATH="$PWD/target/py/bin:$PATH"
shared=../shared
[ -f "$shared/tools/capture_bake.py" ] || { echo "SKIPPED: no $shared/tools/capture_bake.py"; exit 0; }
facegen=${FACEGEN:-target/release/facegen}
[ -n "${FACEGEN:-}" ] || cargo build --release -q -p facegen-cli
bake=${BAKE:-target/bench-data/capture_npy_cm}
if [ ! -f "$bake/truth.json" ]; then
  python3 "$shared/tools/capture_bake.py" "$shared/tools/capture_smiles.json" "$bake" --format npy --units cm
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The training folder: every take but the withheld ones (hard links, no copies).
withheld=$(python3 -c "import json,sys; t=json.load(open(sys.argv[1])); \
print(' '.join(s['person']+'/'+s['expression'] for s in t['sequences'] if s['withheld']))" "$bake/truth.json")
mkdir -p "$work/cap"
cp -al "$bake"/* "$work/cap/"
for c in $withheld; do rm "$work/cap/$c.npy"; done

echo "== train $work/cap (withheld: $withheld)"
/usr/bin/time -f "wall %e s, peak RSS %M kB" $facegen train "$work/cap" --units cm -o "$work/cap.facegen"
$facegen info "$work/cap.facegen" | grep filled
echo "== the same data complete (all 24 takes), for the time"
/usr/bin/time -f "wall %e s, peak RSS %M kB" $facegen train "$bake" --units cm -o "$work/full.facegen" | tail -1
echo "== crossval --cells $work/cap (each observed cell held out in turn)"
/usr/bin/time -o "$work/time" -f "wall %e s, peak RSS %M kB" $facegen crossval "$work/cap" --cells --units cm 2>/dev/null
cat "$work/time"
echo "== crossval --cells $bake --hold-out (the withheld cells) --together"
$facegen crossval "$bake" --cells --units cm --together --hold-out "$(echo $withheld | tr ' ' ,)" 2>/dev/null
