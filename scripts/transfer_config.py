#!/usr/bin/env python3
"""Write a capture_bake.py configuration for style-transfer checks: N persons x 6 expression types.

Persons are drawn from one seeded distribution (no hand-picked held-out person): amplitude
(log-normal), left/right asymmetry, one or two extra channels from a shared pool (habits people
share), timing (onset, apex, ease, lag), frame rate, length, head sway and drift.

usage: transfer_config.py OUT.json [--persons 10] [--seed 7]
"""
import argparse, json, math, random

ap = argparse.ArgumentParser()
ap.add_argument("out")
ap.add_argument("--persons", type=int, default=10)
ap.add_argument("--seed", type=int, default=7)
args = ap.parse_args()
rng = random.Random(args.seed)

expressions = {
    "smile": {
        "channels": {"mouthSmile_L": 0.6, "mouthSmile_R": 0.6, "cheekSquint_L": 0.45, "cheekSquint_R": 0.45,
                     "eyeSquint_L": 0.25, "eyeSquint_R": 0.25, "mouthDimple_L": 0.15, "mouthDimple_R": 0.15},
        "onset": 0.3, "apex": 0.3, "head": [0.0, 3.0, 4.0]},
    "surprise": {
        "channels": {"browInnerUp_L": 0.6, "browInnerUp_R": 0.6, "browOuterUp_L": 0.55, "browOuterUp_R": 0.55,
                     "eyeWide_L": 0.5, "eyeWide_R": 0.5, "jawOpen": 0.4},
        "onset": 0.14, "apex": 0.28, "head": [0.0, -5.0, 0.0]},
    "disgust": {
        "channels": {"noseSneer_L": 0.6, "noseSneer_R": 0.6, "mouthUpperUp_L": 0.45, "mouthUpperUp_R": 0.45,
                     "browDown_L": 0.35, "browDown_R": 0.35, "eyeSquint_L": 0.3, "eyeSquint_R": 0.3,
                     "mouthFrown_L": 0.2, "mouthFrown_R": 0.2},
        "onset": 0.2, "apex": 0.3, "head": [-4.0, 2.0, -2.0]},
    "sadness": {
        "channels": {"browInnerUp_L": 0.55, "browInnerUp_R": 0.55, "mouthFrown_L": 0.55, "mouthFrown_R": 0.55,
                     "mouthShrugLower": 0.35, "eyeLookDown_L": 0.3, "eyeLookDown_R": 0.3, "mouthPress_L": 0.15,
                     "mouthPress_R": 0.15},
        "onset": 0.35, "apex": 0.3, "head": [0.0, 6.0, 0.0]},
    "anger": {
        "channels": {"browDown_L": 0.65, "browDown_R": 0.65, "eyeSquint_L": 0.35, "eyeSquint_R": 0.35,
                     "mouthPress_L": 0.4, "mouthPress_R": 0.4, "noseSneer_L": 0.25, "noseSneer_R": 0.25,
                     "jawForward": 0.2},
        "onset": 0.16, "apex": 0.32, "head": [0.0, -3.0, 0.0]},
    "devious_smirk": {
        "channels": {"mouthSmile_L": 0.7, "mouthDimple_L": 0.35, "noseSneer_L": 0.2, "eyeSquint_L": 0.3,
                     "browDown_R": 0.35, "mouthPress_R": 0.2},
        "onset": 0.15, "apex": 0.25, "head": [-5.0, -4.0, 2.0]},
}
pool = ["browOuterUp", "jawOpen", "mouthStretch", "cheekSquint", "mouthRollLower", "eyeWide", "mouthDimple",
        "browInnerUp", "mouthUpperUp", "mouthShrugUpper"]


def pair(name, a):
    if name in ("jawOpen", "mouthRollLower", "mouthShrugUpper"):
        return {name: a}
    return {f"{name}_L": a, f"{name}_R": a}


persons = {}
for i in range(args.persons):
    extra = {}
    for name in rng.sample(pool, rng.choice([1, 2])):
        extra.update(pair(name, round(rng.uniform(0.05, 0.2), 3)))
    persons[f"P{i:02d}"] = {
        "identity_seed": 1000 + 37 * i,
        "amplitude": round(math.exp(rng.gauss(0.0, 0.18)), 3),
        "asymmetry": round(rng.gauss(0.0, 0.08), 3),
        "fps": rng.choice([30, 60]),
        "seconds_default": round(rng.uniform(2.6, 3.6), 2),
        "onset_scale": round(rng.uniform(0.8, 1.3), 2),
        "apex_scale": round(rng.uniform(0.85, 1.2), 2),
        "ease": round(rng.uniform(0.8, 1.4), 2),
        "lag": round(rng.uniform(0.0, 0.08), 3),
        "head_scale": round(rng.uniform(0.6, 1.3), 2),
        "sway": [round(rng.uniform(0.0, 1.5), 2) for _ in range(3)],
        "drift_deg": round(rng.uniform(1.0, 2.5), 2),
        "drift_cm": round(rng.uniform(0.2, 0.45), 2),
        "end_residual": round(rng.uniform(0.02, 0.07), 3),
        "placement": [round(rng.uniform(-1.5, 1.5), 2) for _ in range(3)],
        "extra": extra,
    }
config = {"noise_white_cm": 0.008, "noise_smooth_cm": 0.006, "noise_rho": 0.9, "pivot": [0.0, -12.0, -3.0],
          "withheld": [], "expressions": expressions, "persons": persons}
with open(args.out, "w") as f:
    json.dump(config, f, indent=1)
print(f"{args.out}: {len(persons)} persons x {len(expressions)} types")
