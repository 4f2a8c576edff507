#!/usr/bin/env bash
# The foundation issue's realism check: bake the ICT-FaceKit smiles (noisy, and the same without
# noise), train on persons M, D, K from npy and from obj, and measure with `facegen eval` how far
# each training sequence's synthesis (world coordinates, head motion included) is from the
# noise-free bake. Needs ../shared and python3 with numpy. Prints a table in millimetres.
set -euo pipefail
cd "$(dirname "$0")/.."
shared=../shared
out=target/bench-data
[ -f "$shared/tools/ict_bake.py" ] || { echo "SKIPPED: $shared/tools/ict_bake.py not found"; exit 0; }
# numpy: the python3 on PATH, else the virtual environment scripts/setup.sh makes (no pip here:
# Debian's Python is externally managed).
python3 -c "import numpy" 2>/dev/null || [ -x target/py/bin/python3 ] || scripts/setup.sh
python3 -c "import numpy" 2>/dev/null || PATH="$PWD/target/py/bin:$PATH"
mkdir -p "$out"
cfg="$shared/tools/ict_smiles.json"
[ -d "$out/ict_npy" ] || python3 "$shared/tools/ict_bake.py" "$cfg" "$out/ict_npy" --format npy >/dev/null
[ -d "$out/ict_obj" ] || python3 "$shared/tools/ict_bake.py" "$cfg" "$out/ict_obj" --format obj >/dev/null
if [ ! -d "$out/ict_clean_npy" ]; then
  python3 - "$cfg" "$out/clean.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1])); c["noise_cm"] = 0.0
json.dump(c, open(sys.argv[2], "w"))
PY
  python3 "$shared/tools/ict_bake.py" "$out/clean.json" "$out/ict_clean_npy" --format npy >/dev/null
fi

cargo build --release -q -p facegen-cli
facegen=target/release/facegen
for format in npy obj; do
  # A manifest that names the M, D, K sequences of the bake.
  root="$out/mdk_$format"
  mkdir -p "$root"
  {
    [ "$format" = npy ] && echo 'topology = "../ict_npy/topology.obj"'
    for p in M D K; do
      for e in soft_affection coy_flirtation devious_smirk; do
        path="../ict_$format/$p/$e"; [ "$format" = npy ] && path="$path.npy"
        printf '[[sequence]]\nperson = "%s"\nexpression = "%s"\npath = "%s"\n' "$p" "$e" "$path"
      done
    done
  } > "$root/dataset.toml"
  $facegen train "$root" -o "$out/mdk_$format.facegen" >/dev/null
  $facegen eval "$out/mdk_$format.facegen" "$out/ict_clean_npy" --json > "$out/eval_$format.json"
done
# The same through `facegen export`, literally: K's devious smirk at its frame count.
$facegen export "$out/mdk_npy.facegen" --style K=1 --expression devious_smirk=1 --frames 108 --format npy \
  -o "$out/export_K_devious_smirk.npy" >/dev/null
python3 - "$out" <<'PY'
import numpy as np, sys
out = sys.argv[1]
a = np.load(f"{out}/export_K_devious_smirk.npy").astype(np.float64)
b = np.load(f"{out}/ict_clean_npy/K/devious_smirk.npy").astype(np.float64)
print(f"facegen export K / devious_smirk (108 frames) vs the noise-free bake: mean {10 * np.linalg.norm(a - b, axis=2).mean():.3f} mm")
PY
python3 - "$out" <<'PY'
import json, sys
import numpy as np
out = sys.argv[1]
rows = {f: {(r["person"], r["expression"]): r for r in json.load(open(f"{out}/eval_{f}.json"))["sequences"]} for f in ("npy", "obj")}
def input_noise(p, e):
    noisy = np.load(f"{out}/ict_npy/{p}/{e}.npy").astype(np.float64)
    clean = np.load(f"{out}/ict_clean_npy/{p}/{e}.npy").astype(np.float64)
    return 10 * np.linalg.norm(noisy - clean, axis=2).mean()
print("| sequence | frames | model, trained from npy (mm) | model, trained from obj (mm) | max, from npy (mm) | noisy input itself (mm) |")
print("|---|---|---|---|---|---|")
for key in sorted(rows["npy"]):
    a, b = rows["npy"][key], rows["obj"][key]
    print(f"| {key[0]} / {key[1]} | {a['frames']} | {10*a['mean_error']:.3f} | {10*b['mean_error']:.3f} | {10*a['max_error']:.3f} | {input_noise(*key):.3f} |")
worst = max(10 * r["mean_error"] for f in rows for r in rows[f].values())
print(f"\nworst mean error {worst:.3f} mm (target <= 0.15 mm): {'met' if worst <= 0.15 else 'MISSED'}")
PY
