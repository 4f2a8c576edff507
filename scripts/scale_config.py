"""A config for ../shared/tools/capture_bake.py with many persons (docs/scale.md).

usage: scale_config.py PERSONS SECONDS OUT.json
The four types of capture_smiles.json plus wide_grin and frown; PERSONS random persons (seeded)
at 30 fps with takes of about SECONDS; no withheld cells.
"""
import json, pathlib, sys, random
tools = pathlib.Path(__file__).resolve().parents[2] / "shared" / "tools"
base = json.load(open(tools / "capture_smiles.json"))
P = int(sys.argv[1]); secs = float(sys.argv[2]); out = sys.argv[3]
ex = dict(base['expressions'])
ex['wide_grin'] = {"channels": {"mouthSmile_L": 0.8, "mouthSmile_R": 0.8, "jawOpen": 0.25, "cheekSquint_L": 0.5, "cheekSquint_R": 0.5}, "onset": 0.2, "apex": 0.3, "head": [0.0, -2.0, 2.0]}
ex['frown'] = {"channels": {"browDown_L": 0.6, "browDown_R": 0.6, "mouthFrown_L": 0.5, "mouthFrown_R": 0.5, "mouthPress_L": 0.3, "mouthPress_R": 0.3}, "onset": 0.25, "apex": 0.3, "head": [0.0, 4.0, 0.0]}
rng = random.Random(7)
persons = {}
for i in range(P):
    persons[f"p{i:02d}"] = {"identity_seed": 1000 + i, "amplitude": rng.uniform(0.8, 1.15), "asymmetry": rng.uniform(-0.15, 0.15),
        "fps": 30, "seconds_default": secs * rng.uniform(0.9, 1.1), "onset_scale": rng.uniform(0.8, 1.3), "apex_scale": rng.uniform(0.85, 1.2),
        "ease": rng.uniform(0.8, 1.4), "lag": rng.uniform(0.02, 0.08), "head_scale": rng.uniform(0.6, 1.3),
        "sway": [rng.uniform(0, 1.5), rng.uniform(0, 1.1), rng.uniform(0, 1)], "drift_deg": rng.uniform(1, 2.5), "drift_cm": rng.uniform(0.2, 0.45),
        "end_residual": rng.uniform(0.03, 0.06), "placement": [rng.uniform(-1, 1), rng.uniform(-0.5, 0.5), rng.uniform(-1, 1)]}
cfg = {k: v for k, v in base.items() if k not in ('persons', 'expressions', 'withheld')}
cfg['persons'] = persons; cfg['expressions'] = ex; cfg['withheld'] = []
json.dump(cfg, open(out, 'w'), indent=1)
