#!/bin/bash
# Regenerates fuzz/seeds/ (docs/fuzzing.md): obj, PLY, npy and manifest seeds from
# make_seeds.py, then a 2 x 2 x 9-frame obj dataset trained into a 7 KB model (the model seed)
# and exported as a .glb and a .gltf (the glTF seeds). Needs python3 with numpy and a built
# facegen (FACEGEN=path/to/facegen, default: target/release/facegen).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
facegen=${FACEGEN:-$here/../target/release/facegen}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
python3 "$here/make_seeds.py"
"$facegen" train ds -o seeds/tiny.fgm --centers 4 > /dev/null
mkdir -p seeds/model seeds/gltf
mv seeds/tiny.fgm seeds/model/tiny.fgm
"$facegen" export seeds/model/tiny.fgm --style p0=1 --expression e0=1 --frames 5 --format glb -o seeds/gltf/a.glb > /dev/null
"$facegen" export seeds/model/tiny.fgm --style p0=0.5,p1=0.5 --expression e1=1 --frames 4 --format gltf -o seeds/gltf/b.gltf > /dev/null
cp -r seeds/* "$here/seeds/"
