#!/usr/bin/env python3
"""Compares `facegen export --rig` weights of every training cell with the rig weights the takes
were baked with (ict_bake.py's ground_truth.json), and plots true against fitted curves for one
take.

usage: rig_check.py FACEGEN MODEL RIG DATA OUT_DIR [--plot PNG] [--take PERSON/EXPRESSION]
Prints the mean |w - w_true| over all cells, frames and shapes, the worst shapes and the rig
residual; needs numpy (and matplotlib for --plot).
"""
import argparse, json, pathlib, subprocess
import numpy as np

ap = argparse.ArgumentParser()
for a in ["facegen", "model", "rig", "data", "out"]:
    ap.add_argument(a)
ap.add_argument("--plot")
ap.add_argument("--take", default="M/soft_affection")
args = ap.parse_args()
out = pathlib.Path(args.out)
out.mkdir(parents=True, exist_ok=True)
truth = json.loads(pathlib.Path(args.data, "ground_truth.json").read_text())
names = truth["expressions"]
errors, residual, fitted = [], [], {}
for seq in truth["sequences"]:
    p, e = seq["person"], seq["expression"]
    path = out / f"{p}_{e}.json"
    subprocess.run([args.facegen, "export", args.model, "--style", f"{p}=1", "--expression", f"{e}=1",
                    "--rig", args.rig, "-o", str(path)], check=True, capture_output=True)
    doc = json.loads(path.read_text())
    assert doc["names"] == names, "the rig's shapes are the bake's"
    w, t = np.array(doc["weights"]), np.array(seq["weights"])
    err = np.abs(w - t)
    errors.append(err)
    residual += doc["residual_mm"]
    fitted[f"{p}/{e}"] = (w, t)
    print(f"{p:>3} {e:<16} {len(t):4d} frames  mean |w - w_true| {err.mean():.4f}  max {err.max():.3f}  "
          f"residual {np.mean(doc['residual_mm']):.3f} mm")
allerr = np.concatenate(errors)
per_shape = allerr.mean(0)
print(f"all {len(errors)} cells, {allerr.shape[0]} frames x {allerr.shape[1]} shapes: mean |w - w_true| "
      f"{allerr.mean():.4f}; worst shape {names[per_shape.argmax()]} {per_shape.max():.4f}; "
      f"rig residual {np.sqrt(np.mean(np.square(residual))):.3f} mm RMS")
for i in np.argsort(-per_shape)[:5]:
    print(f"  {names[i]:<18} {per_shape[i]:.4f}")

if args.plot:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    w, t = fitted[args.take]
    shown = [i for i in np.argsort(-t.max(0)) if t[:, i].max() > 0.02][:8]
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=110)
    for k, i in enumerate(shown):
        c = f"C{k}"
        ax.plot(t[:, i], color=c, lw=2.5, alpha=0.35)
        ax.plot(w[:, i], color=c, lw=1.2, ls="--", label=names[i])
    ax.set_xlabel("frame")
    ax.set_ylabel("weight")
    ax.set_title(f"{args.take}: true rig weights (wide, light) and fitted (dashed)")
    ax.legend(ncol=2, fontsize=8)
    fig.tight_layout()
    fig.savefig(args.plot)
    print(f"wrote {args.plot}")
