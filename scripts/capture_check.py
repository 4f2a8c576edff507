#!/usr/bin/env python3
"""Scores a model trained on capture-like data (../shared/tools/capture_bake.py) against the
noise-free twin of the same bake. Prints two tables (millimetres):

1. every observed cell's export (--style P=1 --expression E=1, at its frame count), world
   coordinates, against the clean take: mean over all frames, the first and the last frame;
2. every withheld cell (listed in truth.json, left out of the training folder): the model's
   export beside the mean baseline (the other persons' phase-aligned motion of that expression,
   placed on this person's neutral), both at equal phase with head motion removed.

usage: capture_check.py MODEL CLEAN_NPY_DIR [--facegen PATH] [--units-mm MM_PER_MODEL_UNIT]
CLEAN_NPY_DIR is the clean twin baked with --format npy (centimetres); the model may be in any
units (--units-mm: millimetres per model unit, 1000 for metres).
"""
import argparse, json, pathlib, subprocess, tempfile
import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("model")
ap.add_argument("clean")
ap.add_argument("--facegen", default="target/release/facegen")
ap.add_argument("--units-mm", type=float, default=1000.0)
ap.add_argument("--persons", default="", help="only these persons (comma-separated)")
args = ap.parse_args()
clean = pathlib.Path(args.clean)
truth = json.loads((clean / "truth.json").read_text())
info = json.loads(subprocess.run([args.facegen, "info", "--json", args.model], check=True,
                                 capture_output=True, text=True).stdout)
persons = set(info["persons"])
tmp = pathlib.Path(tempfile.mkdtemp())
PHASES = np.linspace(0.0, 1.0, 50)


def quat_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def local(seq, frames_cm):
    """The clean take with its true head motion removed (cm)."""
    pivot = np.asarray(seq["pivot"])
    out = np.empty_like(frames_cm)
    for t, pose in enumerate(seq["poses"]):
        r = quat_matrix(pose["rotation_xyzw"])
        out[t] = (frames_cm[t] - pivot - np.asarray(pose["translation"])) @ r + pivot
    return out


def at_phases(frames):
    """Frames resampled at equal phase (cumulative frame-to-frame displacement, Eq. 3)."""
    steps = np.linalg.norm((frames[1:] - frames[:-1]).reshape(len(frames) - 1, -1), axis=1)
    q = np.concatenate([[0.0], np.cumsum(steps)])
    u = q / q[-1] if q[-1] > 0 else np.linspace(0, 1, len(frames))
    flat = frames.reshape(len(frames), -1)
    return np.stack([np.interp(PHASES, u, flat[:, k]) for k in range(flat.shape[1])], 1).reshape(
        len(PHASES), -1, 3)


def kabsch_error(a, b):
    """Mean vertex distance between a and b after the rigid fit of a onto b."""
    ca, cb = a.mean(0), b.mean(0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1, 1, d]) @ u.T
    return np.linalg.norm((a - ca) @ r.T + cb - b, axis=1).mean()


def export(p, e, frames, head=True):
    out = tmp / f"{p}_{e}.npy"
    subprocess.run([args.facegen, "export", args.model, "--style", f"{p}=1", "--expression",
                    f"{e}=1", "--frames", str(frames), "-o", str(out)]
                   + ([] if head else ["--no-head-motion"]), check=True, capture_output=True)
    return np.load(out).astype(np.float64) * args.units_mm / 10.0  # -> cm


def mm(x):
    return 10.0 * x


seqs = {(s["person"], s["expression"]): s for s in truth["sequences"]}
takes = {k: np.load(clean / k[0] / f"{k[1]}.npy").astype(np.float64) for k in seqs}
only = set(filter(None, args.persons.split(",")))
print("Observed cells, world coordinates (mm):")
print(f"{'cell':<22} {'frames':>6} {'mean':>7} {'first':>7} {'last':>7} {'worst frame':>11}")
observed = []
for (p, e), s in seqs.items():
    if s["withheld"] or p not in persons or (only and p not in only):
        continue
    got = export(p, e, s["frames"])
    d = mm(np.linalg.norm(got - takes[p, e], axis=2).mean(axis=1))
    observed.append(d)
    print(f"{p + '/' + e:<22} {len(d):>6} {d.mean():7.3f} {d[0]:7.3f} {d[-1]:7.3f} {d.max():11.3f}")
if observed:
    print(f"all observed cells: mean {np.mean([d.mean() for d in observed]):.3f}, worst cell "
          f"{max(d.mean() for d in observed):.3f}, worst first frame "
          f"{max(d[0] for d in observed):.3f}, worst last frame {max(d[-1] for d in observed):.3f}")

print("\nWithheld cells, equal phase, head motion removed (mm):")
print(f"{'cell':<22} {'model':>7} {'mean baseline':>13} {'ratio':>6}")
for (p, e), s in seqs.items():
    if not s["withheld"] or p not in persons or (only and p not in only):
        continue
    real = at_phases(local(s, takes[p, e]))
    got = at_phases(export(p, e, s["frames"], head=False))
    others = [k for k, o in seqs.items() if k[1] == e and k[0] != p and not o["withheld"]
              and k[0] in persons]
    motion = np.mean([at_phases(local(seqs[k], takes[k])) - local(seqs[k], takes[k])[0]
                      for k in others], axis=0)
    mine = next(k for k, o in seqs.items() if k[0] == p and not o["withheld"])
    baseline = local(seqs[mine], takes[mine])[0] + motion
    m = mm(np.mean([kabsch_error(g, r) for g, r in zip(got, real)]))
    b = mm(np.mean([kabsch_error(g, r) for g, r in zip(baseline, real)]))
    print(f"{p + '/' + e:<22} {m:7.3f} {b:13.3f} {m / b:6.2f}")
