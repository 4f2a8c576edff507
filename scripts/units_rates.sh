#!/usr/bin/env bash
# Units and frame rates on capture-like data (docs/time-and-units.md): a bake of
# ../shared/tools/capture_smiles.json as npy in centimetres (persons at 30 and at 60 fps) and its
# noise-free twin. A dataset.toml that names no sequences gives the folder its units and each
# person's rate; the model is trained on it, cells and mixes are exported at their own length
# and rate, resampled, and converted to metres, and each result is measured with numpy.
#
#   scripts/units_rates.sh [NPY_BAKE [CLEAN_TWIN]]    (default: target/bench-data/cap_npy{,_clean})
#
# FACEGEN=path/to/facegen uses that binary instead of building the release one.
# Without a bake it makes one (capture_bake.py --format npy --units cm, about 35 s each).
set -euo pipefail
cd "$(dirname "$0")/.."
# numpy: the system's, or the set-up's target/py (never pip into a system Python).
python3 -c "import numpy" 2>/dev/null || PATH="$PWD/target/py/bin:$PATH"
shared=../shared
out=target/units-rates
data=${1:-target/bench-data/cap_npy}
clean=${2:-${data}_clean}
if [ ! -d "$data" ] || [ ! -d "$clean" ]; then
  [ -f "$shared/tools/capture_bake.py" ] || { echo "SKIPPED: no bake and no $shared/tools/capture_bake.py"; exit 0; }
  cfg="$shared/tools/capture_smiles.json"
  [ -d "$data" ] || python3 "$shared/tools/capture_bake.py" "$cfg" "$data" --format npy --units cm >/dev/null
  [ -d "$clean" ] || python3 "$shared/tools/capture_bake.py" "$cfg" "$clean" --format npy --units cm --clean >/dev/null
fi
if [ -z "${FACEGEN:-}" ]; then
  cargo build --release -q -p facegen-cli
  FACEGEN=target/release/facegen
fi
facegen=$(cd "$(dirname "$FACEGEN")" && pwd)/$(basename "$FACEGEN")
rm -rf "$out"; mkdir -p "$out/data"

# The bake's folders, linked, with a manifest that names no sequences: units and per-person fps
# from the bake's truth.json.
for p in "$data"/*/; do ln -s "$(cd "$p" && pwd)" "$out/data/$(basename "$p")"; done
ln -s "$(cd "$data" && pwd)/topology.obj" "$out/data/topology.obj"
python3 - "$data/truth.json" > "$out/data/dataset.toml" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))
print(f'units = "{t["units"]}"')
rates = {s["person"]: s["fps"] for s in t["sequences"]}
for p, f in sorted(rates.items()):
    print(f"\n[person.{p}]\nfps = {f}")
PY
$facegen train "$out/data" -o "$out/model.facegen" > "$out/train.txt"
sed -n 2p "$out/train.txt"
grep -m1 ' frames  mean ' "$out/train.txt"

mix() { $facegen export "$out/model.facegen" --format npy --no-head-motion "$@" | sed 's/^/  /'; }
mix --style D=1 --expression soft_affection=1 -o "$out/D.npy"
mix --style M=1 --expression soft_affection=1 -o "$out/M.npy"
mix --style M=1 --expression soft_affection=1 --fps 120 -o "$out/M120.npy"
mix --style M=1 --expression soft_affection=1 --fps 30 -o "$out/M30.npy"
mix --style D=1,M=1 --expression soft_affection=1 -o "$out/DM.npy"
mix --style D=1,M=1 --expression soft_affection=1 --fps 60 -o "$out/DM60.npy"
mix --style M=1 --expression soft_affection=1 --units m -o "$out/M_m.npy"
$facegen export "$out/model.facegen" --style M=1 --expression soft_affection=1 --units m -o "$out/M_m.glb" | sed 's/^/  /'

python3 - "$out" "$clean" <<'PY'
import json, sys
import numpy as np
out, clean = sys.argv[1:]
truth = {(s["person"], s["expression"]): s for s in json.load(open(f"{clean}/truth.json"))["sequences"]}
load = lambda name: np.load(f"{out}/{name}.npy").astype(np.float64)
secs = lambda frames, fps: (frames - 1) / fps
D, M = truth["D", "soft_affection"], truth["M", "soft_affection"]
print("\n| export (soft_affection, head motion off) | frames | fps | first to last frame |")
print("|---|---|---|---|")
for name, label, fps in [("D", "D=1 (training cell)", 30), ("M", "M=1 (training cell)", 60),
                         ("M120", "M=1 --fps 120", 120), ("M30", "M=1 --fps 30", 30),
                         ("DM", "D=1,M=1 (50/50)", 30), ("DM60", "D=1,M=1 --fps 60", 60)]:
    n = load(name).shape[0]
    print(f"| {label} | {n} | {fps} | {secs(n, fps):.4f} s |")
blend = 0.5 * secs(D["frames"], D["fps"]) + 0.5 * secs(M["frames"], M["fps"])
old = round(0.5 * D["frames"] + 0.5 * M["frames"])
print(f"\ntraining takes: D {D['frames']} frames at {D['fps']} fps ({secs(D['frames'], D['fps']):.4f} s), "
      f"M {M['frames']} at {M['fps']} ({secs(M['frames'], M['fps']):.4f} s); 50/50 blend {blend:.4f} s; "
      f"blending frame counts instead: {old} frames = {secs(old, 30):.4f} s at 30 fps")
m, m120 = load("M"), load("M120")
print(f"M --fps 120, every 2nd frame vs the 60 fps export: largest difference {np.abs(m120[::2] - m).max():.3g} cm")
m_m = load("M_m")
print(f"M --units m vs the cm export x 0.01: largest difference {np.abs(m_m - 0.01 * m).max():.3g} m "
      f"(f32 rounding of ~{np.abs(m_m).max():.2f} m); head height {np.ptp(m[0, :, 1]):.2f} cm = {np.ptp(m_m[0, :, 1]):.4f} m")
PY
