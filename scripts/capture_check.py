#!/usr/bin/env python3
"""Scores a model trained on capture-like data (../shared/tools/capture_bake.py) against the
noise-free twin of the same bake. Prints two tables (millimetres):

1. every observed cell's export (--style P=1 --expression E=1, at its frame count), world
   coordinates, against the clean take: mean over all frames, the first and the last frame;
2. every withheld cell (listed in truth.json, left out of the training folder): the model's
   export beside the mean baseline (the other persons' phase-aligned motion of that expression,
   placed on this person's neutral), both at equal phase with head motion removed. The baseline
   is built from the takes the model trained on (--noisy) with the true head poses removed and
   phase-aligned by the clean twin's phase: all it is spared is the noise of the phase and pose.

3. with --held-out P,Q --takes NOISY_DIR: persons left out of training. `analyze` classifies each
   of their takes; `add-person` from one take predicts their other types, scored like table 2
   against the mean baseline placed on the neutral from the first frame of the take seen, and
   against a second mean baseline built the way the model sees the data: the added model's
   export of the training persons' mean style (equal weights) on the added person's neutral
   (`--style P1=1,P2=1,... --geometry NEW=1`), which is their mean motion of that type, its
   poses and phases estimated from the noisy takes as the model estimated them. The first
   baseline is the stronger: it is phase-aligned by the clean twin, which no method sees.

usage: capture_check.py MODEL CLEAN_NPY_DIR [--facegen PATH] [--units-mm MM_PER_MODEL_UNIT]
                        [--held-out P,Q --takes NOISY_DIR]
CLEAN_NPY_DIR is the clean twin baked with --format npy (centimetres); the model may be in any
units (--units-mm: millimetres per model unit, 1000 for metres).
"""
import argparse, atexit, functools, json, pathlib, shutil, subprocess, tempfile
import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("model")
ap.add_argument("clean")
ap.add_argument("--facegen", default="target/release/facegen")
ap.add_argument("--units-mm", type=float, default=1000.0)
ap.add_argument("--persons", default="", help="only these persons (comma-separated)")
ap.add_argument("--held-out", default="", help="persons left out of training (comma-separated)")
ap.add_argument("--style", default="offset", help="add-person's style estimate for --held-out")
ap.add_argument("--takes", help="the noisy bake (the training data's format) for --held-out")
ap.add_argument("--noisy", help="the noisy bake as npy (cm): the mean baseline is built from it, as "
                "the model is, rather than from the clean twin")
args = ap.parse_args()
clean = pathlib.Path(args.clean)
truth = json.loads((clean / "truth.json").read_text())
info = json.loads(subprocess.run([args.facegen, "info", "--json", args.model], check=True,
                                 capture_output=True, text=True).stdout)
persons = set(info["persons"])
tmp = pathlib.Path(tempfile.mkdtemp())  # the exports, hundreds of MB: gone at exit
atexit.register(shutil.rmtree, tmp, ignore_errors=True)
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


def at_phases(frames, phase_of=None):
    """Frames resampled at equal phase (cumulative frame-to-frame displacement, Eq. 3, of
    `phase_of`, by default of the frames themselves)."""
    source = frames if phase_of is None else phase_of
    steps = np.linalg.norm((source[1:] - source[:-1]).reshape(len(source) - 1, -1), axis=1)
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


def export(p, e, frames, head=True, model=None, geometry=None):
    """Cell (p, e) exported (p: a person or a style mix `P=W,...`; geometry: the neutral's
    person, by default the style's), cm."""
    out = tmp / f"{p}_{e}.npy"
    style = p if "=" in p else f"{p}=1"
    subprocess.run([args.facegen, "export", model or args.model, "--style", style, "--expression",
                    f"{e}=1", "--frames", str(frames), "-o", str(out)]
                   + ([] if head else ["--no-head-motion"])
                   + (["--geometry", f"{geometry}=1"] if geometry else []),
                   check=True, capture_output=True)
    return np.load(out).astype(np.float64) * args.units_mm / 10.0  # -> cm


def mm(x):
    return 10.0 * x


@functools.cache
def real_at_phases(p, e):
    """The clean take (p, e), head motion removed, at equal phase (made once per cell)."""
    return at_phases(local(seqs[p, e], takes[p, e]))


def error_mm(frames, real):
    """Mean error (mm) of `frames` (cm) resampled at equal phase against `real`."""
    return mm(np.mean([kabsch_error(g, r) for g, r in zip(at_phases(frames), real)]))


def predicted(p, e, got, seen):
    """Errors (mm) of a prediction `got` (no head motion) of cell (p, e) and of the mean
    baseline on the neutral of take `seen`, both at equal phase with head motion removed."""
    real = real_at_phases(p, e)
    others = [k for k, o in seqs.items() if k[1] == e and k[0] != p and not o["withheld"]
              and k[0] in persons]

    def seen_as_data(k):
        return local(seqs[k], noisy(k))

    motion = np.mean([at_phases(seen_as_data(k), local(seqs[k], takes[k])) - seen_as_data(k)[0]
                      for k in others], axis=0)
    baseline = seen_as_data(seen)[0] + motion
    m = error_mm(got, real)
    b = mm(np.mean([kabsch_error(g, r) for g, r in zip(baseline, real)]))
    return m, b


seqs = {(s["person"], s["expression"]): s for s in truth["sequences"]}
takes = {k: np.load(clean / k[0] / f"{k[1]}.npy").astype(np.float64) for k in seqs}


def noisy(k):
    """Take k as the model saw it (noisy, when --noisy is given), cm."""
    if not args.noisy:
        return takes[k]
    return np.load(pathlib.Path(args.noisy) / k[0] / f"{k[1]}.npy").astype(np.float64)
only = set(filter(None, args.persons.split(",")))
print("Observed cells, world coordinates (mm); with --noisy also the glitch frame: how far its "
      "thrown vertices were off the clean take, and how far the model's are:")
print(f"{'cell':<22} {'frames':>6} {'mean':>7} {'first':>7} {'last':>7} {'worst frame':>11}"
      f"{'  glitch: thrown  model' if args.noisy else ''}")
observed = []
for (p, e), s in seqs.items():
    if s["withheld"] or p not in persons or (only and p not in only):
        continue
    got = export(p, e, s["frames"])
    d = mm(np.linalg.norm(got - takes[p, e], axis=2).mean(axis=1))
    observed.append(d)
    glitch = ""
    if args.noisy:
        off = mm(np.linalg.norm(noisy((p, e)) - takes[p, e], axis=2))
        t = int(off.max(axis=1).argmax())
        thrown = off[t] > 1.0
        model_off = mm(np.linalg.norm(got[t] - takes[p, e][t], axis=1))[thrown]
        glitch = f"  {off[t][thrown].mean():7.2f} {model_off.mean():6.3f}"
    print(f"{p + '/' + e:<22} {len(d):>6} {d.mean():7.3f} {d[0]:7.3f} {d[-1]:7.3f} {d.max():11.3f}"
          f"{glitch}")
if observed:
    print(f"all observed cells: mean {np.mean([d.mean() for d in observed]):.3f}, worst cell "
          f"{max(d.mean() for d in observed):.3f}, worst first frame "
          f"{max(d[0] for d in observed):.3f}, worst last frame {max(d[-1] for d in observed):.3f}")

print("\nWithheld cells, equal phase, head motion removed (mm):")
print(f"{'cell':<22} {'model':>7} {'mean baseline':>13} {'ratio':>6}")
for (p, e), s in seqs.items():
    if not s["withheld"] or p not in persons or (only and p not in only):
        continue
    mine = next(k for k, o in seqs.items() if k[0] == p and not o["withheld"])
    m, b = predicted(p, e, export(p, e, s["frames"], head=False), mine)
    print(f"{p + '/' + e:<22} {m:7.3f} {b:13.3f} {m / b:6.2f}")

if args.held_out:
    print("\nPersons left out of training: analyze, and add-person from one take (mm, equal phase, "
          "head motion removed):")
    print(f"{'person':<8} {'take seen':<18} {'analyze':<18} {'predicted':<18} {'model':>7} "
          f"{'mean baseline':>13} {'ratio':>6} {'model mean':>10} {'ratio':>6}")
    wins = model_wins = pairs = correct = classified = 0
    mean_style = ",".join(f"{q}=1" for q in sorted(persons))
    for p in args.held_out.split(","):
        for (q, e0), s0 in seqs.items():
            if q != p:
                continue
            take = pathlib.Path(args.takes) / p / e0
            if not take.exists():
                take = take.with_suffix(".npy")
            found = json.loads(subprocess.run([args.facegen, "analyze", args.model, str(take),
                                               "--json"], check=True, capture_output=True,
                                              text=True).stdout)["expression"]
            classified += 1
            correct += found == e0
            added = tmp / f"added_{p}_{e0}.facegen"
            subprocess.run([args.facegen, "add-person", args.model, "--name", f"new_{p}",
                            f"{e0}={take}", "--style", args.style, "-o", str(added)], check=True, capture_output=True)
            for (r, e), s in seqs.items():
                if r != p or e == e0:
                    continue
                got = export(f"new_{p}", e, s["frames"], head=False, model=added)
                m, b = predicted(p, e, got, (p, e0))
                mean = export(mean_style, e, s["frames"], head=False, model=added,
                              geometry=f"new_{p}")
                bm = error_mm(mean, real_at_phases(p, e))
                pairs += 1
                wins += m < b
                model_wins += m < bm
                print(f"{p:<8} {e0:<18} {found:<18} {e:<18} {m:7.3f} {b:13.3f} {m / b:6.2f} "
                      f"{bm:10.3f} {m / bm:6.2f}")
    print(f"analyze: {correct} of {classified} takes classified correctly; add-person beat the mean "
          f"baseline in {wins} of {pairs} pairs, the model's mean baseline in {model_wins}")
