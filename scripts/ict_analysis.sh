#!/usr/bin/env bash
# The analysis issue's check on the ICT-FaceKit smiles: leave-one-person-out cross-validation
# against the two baselines (noisy data, noise-free data, and Eq. 17 with the raw-coefficient
# residual), add-person + export for a held-out person against their real sequences, and the
# figures of `facegen plot` for the README (written to assets/figures).
# Data: ICT_NPY and ICT_CLEAN (default target/bench-data/ict_npy and ict_clean_npy, which
# scripts/ict_accuracy.sh bakes). Prints the tables; numbers are in the data's units (cm).
set -euo pipefail
cd "$(dirname "$0")/.."
npy=${ICT_NPY:-target/bench-data/ict_npy}
clean=${ICT_CLEAN:-target/bench-data/ict_clean_npy}
for d in "$npy" "$clean"; do
  [ -f "$d/topology.obj" ] || { echo "SKIPPED: no ICT data at $d (run scripts/ict_accuracy.sh, or set ICT_NPY / ICT_CLEAN)"; exit 0; }
done
cargo build --release -q -p facegen-cli
facegen=target/release/facegen
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "== crossval $npy"
$facegen crossval "$npy" 2>/dev/null
echo "== crossval $npy --metric coefficients (Eq. 17 with the residual between raw coefficients)"
$facegen crossval "$npy" --metric coefficients 2>/dev/null | tail -8
for n in 32 128; do
  echo "== crossval $npy --linear-samples $n"
  $facegen crossval "$npy" --linear-samples "$n" 2>/dev/null | tail -8
done
echo "== crossval $clean (no tracking noise)"
$facegen crossval "$clean" 2>/dev/null | tail -8

echo "== add-person S (from coy_flirtation) to a model of D, K, M; export; compare at equal phase"
mkdir -p "$work/dkm"
cp "$npy/topology.obj" "$work/dkm/"
for p in D K M; do ln -s "$(realpath "$npy/$p")" "$work/dkm/$p"; done
$facegen train "$work/dkm" -o "$work/dkm.facegen" >/dev/null
$facegen add-person "$work/dkm.facegen" --name S "$npy/S/coy_flirtation.npy" -o "$work/dkms.facegen"
for e in soft_affection devious_smirk; do
  $facegen export "$work/dkms.facegen" --style S=1 --expression "$e=1" -o "$work/S_$e" >/dev/null
  echo "-- export S / $e against S's real sequences"
  $facegen analyze "$work/dkms.facegen" "$work/S_$e" \
    --reference "$npy/S/$e.npy" "$npy/S/coy_flirtation.npy" "$npy/S/"$([ "$e" = soft_affection ] && echo devious_smirk || echo soft_affection).npy \
    | sed -n '/^expression type:/p;/error at equal phase/,$p'
done

echo "-- the added person in world coordinates (head motion and timing included), facegen eval"
$facegen eval "$work/dkms.facegen" "$npy" | grep -E '^(person|S) '
$facegen export "$work/dkms.facegen" --style S=1 --expression coy_flirtation=1 -o "$work/S_coy" >/dev/null
echo "-- export S / coy_flirtation (the type it was estimated from), facial motion at equal phase"
$facegen analyze "$work/dkms.facegen" "$work/S_coy" \
  --reference "$npy/S/coy_flirtation.npy" "$npy/S/soft_affection.npy" "$npy/S/devious_smirk.npy" | sed -n '/error at equal phase/,+1p'

echo "== figures of a model trained on all of $npy -> assets/figures"
$facegen train "$npy" -o "$work/ict.facegen" >/dev/null
$facegen plot "$work/ict.facegen" --out assets/figures
$facegen plot "$work/ict.facegen" --data "$npy" --out "$work/data-figures"
cp "$work/data-figures/displacement.png" assets/figures/displacement_data.png
cp "$work/data-figures/displacement.svg" assets/figures/displacement_data.svg
