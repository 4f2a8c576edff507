#!/usr/bin/env python3
"""numpy baseline for benches/train.rs: facegen's whole training, stage by stage, written as
plain numpy (vectorized where natural, float32 where facegen keeps float32 data, float64 where
it computes in float64), on the same npy dataset. Prints one JSON line: the time of each stage,
the process's CPU time for the whole (all threads, BLAS's included) and the reconstruction error of every training sequence, so that a reader can check that it is
the same computation as facegen's.

    baseline_train.py DATA PERSON...     DATA/<person>/<expression>.npy, DATA/topology.obj

Reads every person's sequences (as facegen's read of the folder does) and trains on PERSON...

Stages and defaults follow facegen-core (TrainConfig::default()):
  read       np.load of every sequence, the faces of topology.obj (src/read)
  align      person neutral, reweighted Procrustes per frame, despike (src/align.rs, Eq. 1-2)
  embed      cumulative displacement in leading PCA components (src/embed.rs, Eq. 3)
  map        GRBF kernel vector, ridge solve of B (src/kernel.rs, src/map.rs, Eq. 4-6)
  decompose  head pivot + head coefficients (src/head.rs), motion and head HOSVD in the cycle
             metric, geometry HOSVD (src/decompose.rs, src/geometry.rs, Eq. 7, 10-13)
  evaluate   every frame of every training cell, head motion included (src/evaluate.rs)
"""
import json
import os
import sys
import time

import numpy as np

CENTERS, WIDTH, SMOOTHING, HEAD_SMOOTHING = 24, 1.0, 1e-3, 1e-4
ENERGY, PHASE_COMPONENTS, ALIGN_ITERATIONS, POSE_VERTICES = 0.999, 6, 6, 4000
SPIKE_FACTOR, SPIKE_TAIL, SPIKE_MOTION = 10.0, 3.0, 0.1
PULSE_WINDOW = 0.15  # the running median of the phases, a share of the take (embed.rs)
SMOOTH_SHARE, SMOOTH_MIN = 0.04, 0.7  # the Gaussian after it: sd as a share of the take, frames


# ---- read ----------------------------------------------------------------------------------

def read(root):
    faces = [[int(i.split("/")[0]) - 1 for i in line.split()[1:]]
             for line in open(os.path.join(root, "topology.obj")) if line.startswith("f ")]
    cells = {}
    expressions = set()
    for p in sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d))):
        for name in sorted(os.listdir(os.path.join(root, p))):
            if name.endswith(".npy"):
                x = np.load(os.path.join(root, p, name))
                cells[p, name[:-4]] = x.reshape(x.shape[0], -1).astype(np.float32, copy=False)
                expressions.add(name[:-4])
    return faces, cells, sorted(expressions)


def neighbours(faces, vertices):
    """Each vertex's mesh neighbours (the vertices it shares a face edge with), as a V x D
    table padded with index V (a row the caller appends), and their counts."""
    a = np.concatenate([np.array(f) for f in faces])
    b = np.concatenate([np.roll(f, -1) for f in faces])
    pairs = np.unique(np.stack([np.r_[a, b], np.r_[b, a]], 1), axis=0)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    counts = np.bincount(pairs[:, 0], minlength=vertices)
    table = np.full((vertices, counts.max()), vertices)
    slot = np.arange(len(pairs)) - np.r_[0, np.cumsum(counts)][pairs[:, 0]]
    table[pairs[:, 0], slot] = pairs[:, 1]
    return table, counts


# ---- align ---------------------------------------------------------------------------------

def kabsch(src, dst, w):
    cs = w @ src / w.sum()
    cd = w @ dst / w.sum()
    h = (src - cs).T @ ((dst - cd) * w[:, None])
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return r, cd - r @ cs


def robust_fit(source, target, stride, init):
    """Pose (R, t) taking `source` onto `target`: weighted Procrustes on every stride-th vertex,
    Cauchy weights from the residuals' median, ALIGN_ITERATIONS rounds."""
    src = source.reshape(-1, 3)[::stride].astype(np.float64)
    dst = target.reshape(-1, 3)[::stride].astype(np.float64)
    r, t = init
    w = np.ones(len(src))
    warm = not (np.array_equal(r, np.eye(3)) and not t.any())
    for i in range(ALIGN_ITERATIONS):
        if i > 0 or warm:
            res = np.linalg.norm(src @ r.T + t - dst, axis=1)
            scale = max(2.385 * 1.4826 * np.partition(res, len(res) // 2)[len(res) // 2], 1e-9)
            w = 1.0 / (1.0 + (res / scale) ** 2)
        r, t = kabsch(src, dst, w)
    return r, t


def apply(pose, x):
    r, t = pose
    return (x.reshape(-1, 3) @ r.T.astype(np.float32) + t.astype(np.float32)).reshape(-1)


IDENTITY = (np.eye(3), np.zeros(3))


def person_neutral(firsts, stride):
    neutral, poses = firsts[0], [IDENTITY] * len(firsts)
    for _ in range(2):
        poses = [robust_fit(f, neutral, stride, p) for f, p in zip(firsts, poses)]
        neutral = np.mean([apply(p, f) for f, p in zip(firsts, poses)], axis=0,
                          dtype=np.float64).astype(np.float32)
    return neutral, poses


def track(frames, neutral, first, stride):
    pose, motion, world = first, np.empty_like(frames), []
    for t, frame in enumerate(frames):
        pose = robust_fit(frame, neutral, stride, pose)
        motion[t] = apply(pose, frame) - neutral
        r, tr = pose
        world.append((r.T, -r.T @ tr))
    return motion, world


def despike(motion, table, counts):
    """Puts back (frame, vertex) values thrown off the surface: a second-difference residual
    in time that stands out from its mesh neighbours' and is a local maximum in both. Works
    vertex-major (V x T x 3), padded with a zero vertex for the neighbour table."""
    frames, vertices = motion.shape[0], len(counts)
    m = motion.reshape(frames, vertices, 3).transpose(1, 0, 2).copy()
    for _ in range(2):
        r = np.zeros((vertices + 1, frames, 3), dtype=m.dtype)
        r[:-1, 1:-1] = m[:, 1:-1] - 0.5 * (m[:, :-2] + m[:, 2:])
        r[:-1, 0] = m[:, 0] - (2 * m[:, 1] - m[:, 2])
        r[:-1, -1] = m[:, -1] - (2 * m[:, -2] - m[:, -3])
        around = r[table].sum(axis=1) / np.maximum(counts, 1)[:, None, None]
        spike = r[:-1] - around
        score = np.linalg.norm(spike, axis=2)
        n = score.size
        at = [n // 2, int(n * 0.999)]
        low, tail = np.partition(score, at, axis=None)[at]
        lengths = np.linalg.norm(m, axis=2)
        moving = np.partition(lengths, int(n * 0.99), axis=None)[int(n * 0.99)]
        threshold = max(SPIKE_FACTOR * low, SPIKE_TAIL * tail, SPIKE_MOTION * moving)
        peak = score > threshold
        peak[:, 1:] &= score[:, 1:] >= score[:, :-1]
        peak[:, :-1] &= score[:, :-1] >= score[:, 1:]
        padded = np.vstack([score, np.full((1, frames), -np.inf, dtype=score.dtype)])
        peak &= score >= padded[table].max(axis=1)
        if not peak.any():
            break
        m[peak] -= spike[peak]
    motion[:] = m.transpose(1, 0, 2).reshape(frames, -1)


# ---- embed ---------------------------------------------------------------------------------

def running_median(x, half):
    """Median over 2 half + 1 frames centred on each, narrower toward the ends."""
    n = len(x)
    out = x.copy()
    if n > 2 * half:
        windows = np.lib.stride_tricks.sliding_window_view(x, 2 * half + 1, axis=0)
        out[half:n - half] = np.median(windows, axis=-1)
    for t in [*range(min(half, n)), *range(max(n - half, half), n)]:
        h = min(half, t, n - 1 - t)
        out[t] = np.median(x[t - h:t + h + 1], axis=0)
    return out


def phases(motion):
    frames, dim = motion.shape
    g = (motion @ motion.T).astype(np.float64)
    c = np.eye(frames) - 1.0 / frames
    lam, vec = np.linalg.eigh(c @ g @ c)
    lam, vec = lam[::-1], vec[:, ::-1]
    values = np.maximum(lam[:frames - 1], 0.0)
    median = values[len(values) // 2]
    k = max(1, int(np.cumprod(values[:PHASE_COMPONENTS] > 4.0 * median).sum()))
    coords = running_median(vec[:, :k] * np.sqrt(values[:k]), max(1, int(PULSE_WINDOW * frames / 2 + 0.5)))
    sigma = max(SMOOTH_SHARE * frames, SMOOTH_MIN)
    r = int(np.ceil(3 * sigma))
    kernel = np.exp(-0.5 * ((np.arange(2 * r + 1) - r) / sigma) ** 2)
    kernel /= kernel.sum()
    padded = np.vstack([np.repeat(coords[:1], r, 0), coords, np.repeat(coords[-1:], r, 0)])
    smoothed = np.stack([np.convolve(padded[:, c], kernel, "valid") for c in range(k)], 1)
    noise = k * median / dim * (np.diff(np.r_[0.0, kernel, 0.0]) ** 2).sum()
    steps = np.sqrt(np.maximum((np.diff(smoothed, axis=0) ** 2).sum(1) - noise, 0.0))
    q = np.r_[0.0, np.cumsum(steps)]
    return q / q[-1] if q[-1] > np.finfo(float).eps else np.linspace(0.0, 1.0, frames)


# ---- map -----------------------------------------------------------------------------------

SIGMA = WIDTH * 2 * np.sin(np.pi / CENTERS)


def psi(u):
    """Kernel vectors of phases u (T x K, float32 as facegen makes them): Gaussians on the
    circle, 1, cos, sin, drift u and bend 4u(1-u)."""
    a = 2 * np.pi * np.asarray(u, dtype=np.float64)[:, None]
    r = 2 * np.abs(np.sin((a - 2 * np.pi * np.arange(CENTERS) / CENTERS) / 2))
    d = np.asarray(u, dtype=np.float64)
    return np.column_stack([np.exp(-r ** 2 / (2 * SIGMA ** 2)), np.ones_like(d),
                            np.cos(a[:, 0]), np.sin(a[:, 0]), d, 4 * d * (1 - d)]
                           ).astype(np.float32)


def grbf_fit(u, samples, smoothing):
    """B (K x D) of Eq. 6: ridge on the Gaussian and drift terms, not on 1, cos, sin."""
    p = psi(u).astype(np.float64)
    normal = p.T @ p
    energy = max(np.trace(normal[:CENTERS, :CENTERS]) / CENTERS, np.finfo(float).eps)
    ridge = np.full(len(normal), smoothing * energy + 1e-12 * max(energy, 1.0))
    ridge[CENTERS:CENTERS + 3] = 1e-12 * max(energy, 1.0)
    solver = np.linalg.solve(normal + np.diag(ridge), p.T)
    return (solver @ samples.astype(np.float64)).astype(np.float32)


# ---- decompose -----------------------------------------------------------------------------

def mat2quat(r):
    """Unit quaternion [x, y, z, w] of a rotation matrix (Shepperd's method)."""
    tr = np.trace(r)
    i = np.argmax([tr, r[0, 0], r[1, 1], r[2, 2]])
    if i == 0:
        s = 2 * np.sqrt(1 + tr)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4]
    elif i == 1:
        s = 2 * np.sqrt(1 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s]
    elif i == 2:
        s = 2 * np.sqrt(1 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s]
    else:
        s = 2 * np.sqrt(1 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4, (r[1, 0] - r[0, 1]) / s]
    return np.array(q)


def quat2mat(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pivot_of(poses, prior):
    a = [np.eye(3) - r for r, _ in poses]
    normal = sum(x.T @ x for x in a)
    rhs = sum(x.T @ t for x, (_, t) in zip(a, poses))
    mu = 1e-3 * np.trace(normal) / 3 + 1e-12
    return np.linalg.solve(normal + mu * np.eye(3), rhs + mu * prior)


def head_samples(world, pivot):
    """Per frame [r, q]: residual translation about the pivot, quaternion on one hemisphere."""
    out, prev = [], None
    for r, t in world:
        q = mat2quat(r)
        if (prev is None and q[3] < 0) or (prev is not None and q @ prev < 0):
            q = -q
        prev = q
        out.append(np.r_[t - (pivot - r @ pivot), q])
    return np.array(out, dtype=np.float32)


def cycle_gram(samples=1024):
    p = psi(np.arange(samples) / samples).astype(np.float64)
    return p.T @ p / samples


def leading(g, energy):
    lam, vec = np.linalg.eigh(g)
    lam, vec = lam[::-1], vec[:, ::-1]
    values = np.sqrt(np.maximum(lam, 0.0))
    numerical = int(((values > values[0] * 1e-6) & (values > 0)).sum())
    if energy >= 1.0:
        r = numerical
    else:
        before = np.r_[0.0, np.cumsum(values ** 2)[:-1]]
        r = min(max(int((before < energy * (values ** 2).sum()).sum()), 1), numerical)
    vec = vec[:, :r]
    return vec * np.where(vec[np.abs(vec).argmax(0), range(r)] < 0, -1.0, 1.0), values


def hosvd(cells, persons, expressions, energy, metric):
    """HOSVD of persons x expressions cells (K x D each) from the cells' Gram in the metric
    <a, b> = tr(a^T G b): style S, expression E, core, basis F = M V / sigma; returns the cells
    it reconstructs (what the model synthesizes from)."""
    m = np.stack(cells)                                        # cells x K x D, float32
    if metric is None:
        flat = m.reshape(len(cells), -1).astype(np.float64)
        g = flat @ flat.T
    else:
        lam, vec = np.linalg.eigh(metric)
        l = (vec * np.sqrt(np.maximum(lam, 0.0))).astype(np.float32)   # G = L L^T
        flat = np.einsum("kj,ckd->cjd", l, m).reshape(len(cells), -1).astype(np.float64)
        g = flat @ flat.T
    g4 = g.reshape(persons, expressions, persons, expressions)
    s, _ = leading(np.einsum("aebe->ab", g4), energy)
    e, _ = leading(np.einsum("papb->ab", g4), energy)
    v, sigma = leading(g, energy)
    sigma = sigma[:v.shape[1]]
    basis = np.einsum("ck,cd->kd", (v / sigma).astype(np.float32), m.reshape(len(cells), -1))
    core = np.einsum("pi,xj,pxk->ijk", s, e, (v * sigma).reshape(persons, expressions, -1))
    weights = np.einsum("pi,xj,ijk->pxk", s, e, core).reshape(len(cells), -1)
    return (weights.astype(np.float32) @ basis).reshape(m.shape)


# ---- evaluate ------------------------------------------------------------------------------

def reconstruction_error(coefficients, head, neutral, pivot, u, frames):
    """Mean over frames of the mean vertex distance, synthesis (head motion included) against
    the tracked frames, world coordinates."""
    motion = psi(u) @ coefficients + neutral                      # T x 3V, float32
    tau = np.arange(len(u)) / (len(u) - 1)
    h = psi(tau) @ head                                           # T x 7
    errors = []
    for t, x in enumerate(motion):
        r = quat2mat(h[t, 3:].astype(np.float64))
        world = (x.reshape(-1, 3) - pivot) @ r.T + pivot + h[t, :3]
        errors.append(np.linalg.norm(world - frames[t].reshape(-1, 3), axis=1).mean())
    return float(np.mean(errors))


def blas():
    """The BLAS numpy calls (numpy's own build record; "unknown" before numpy 1.26)."""
    try:
        return np.show_config(mode="dicts")["Build Dependencies"]["blas"]["name"]
    except (TypeError, KeyError):
        return "unknown"


def main():
    root, persons = sys.argv[1], sorted(sys.argv[2:])
    times, cpu = {}, {}
    t0, c0 = time.perf_counter(), time.process_time()
    faces, data, expressions = read(root)
    vertices = data[persons[0], expressions[0]].shape[1] // 3
    times["read"], cpu["read"] = time.perf_counter() - t0, time.process_time() - c0

    t = time.perf_counter()
    table, counts = neighbours(faces, vertices)
    stride = -(-vertices // POSE_VERTICES)
    canonical, neutrals, fits = None, [], {}
    for p in persons:
        seqs = [data[p, x] for x in expressions]
        own, poses = person_neutral([s[0] for s in seqs], stride)
        canonical = own if canonical is None else canonical
        to_c = robust_fit(own, canonical, stride, IDENTITY)
        neutral = apply(to_c, own)
        neutrals.append(neutral)
        for x, s, (r, tr) in zip(expressions, seqs, poses):
            first = (to_c[0] @ r, to_c[0] @ tr + to_c[1])
            motion, world = track(s, neutral, first, stride)
            despike(motion, table, counts)
            fits[p, x] = {"motion": motion, "world": world}
    times["align"] = time.perf_counter() - t

    t = time.perf_counter()
    for f in fits.values():
        u = phases(f["motion"])
        f["u"] = np.maximum.accumulate(np.clip(u, 0, 1).astype(np.float32))
        f["u"][0], f["u"][-1] = 0.0, 1.0
        f["phases"] = u
    times["embed"] = time.perf_counter() - t

    t = time.perf_counter()
    for f in fits.values():
        f["B"] = grbf_fit(f["phases"], f["motion"], SMOOTHING)
        del f["motion"]
    times["map"] = time.perf_counter() - t

    t = time.perf_counter()
    cells = [(p, x) for p in persons for x in expressions]
    pivot = pivot_of([w for c in cells for w in fits[c]["world"]],
                     canonical.reshape(-1, 3).astype(np.float64).mean(0))
    heads = []
    for c in cells:
        n = len(fits[c]["world"])
        heads.append(grbf_fit(np.arange(n) / (n - 1), head_samples(fits[c]["world"], pivot),
                              HEAD_SMOOTHING))
    metric = cycle_gram()
    motion = hosvd([fits[c]["B"] for c in cells], len(persons), len(expressions), ENERGY, metric)
    head = hosvd(heads, len(persons), len(expressions), 1.0, metric)
    geometry = hosvd([n[None, :] for n in neutrals], len(persons), 1, 1.0, None)
    times["decompose"] = time.perf_counter() - t

    t = time.perf_counter()
    errors = {}
    for i, c in enumerate(cells):
        errors["/".join(c)] = reconstruction_error(
            motion[i], head[i], geometry[i // len(expressions), 0], pivot.astype(np.float32),
            fits[c]["u"], data[c])
    times["evaluate"] = time.perf_counter() - t
    times["train"] = sum(v for k, v in times.items() if k != "read")
    times["whole"] = time.perf_counter() - t0
    cpu["whole"] = time.process_time() - c0
    cpu["train"] = cpu["whole"] - cpu["read"]
    print(json.dumps({"numpy": np.__version__, "blas": blas(), "secs": times, "cpu_secs": cpu,
                      "errors": errors, "mean_error": float(np.mean(list(errors.values())))}))


if __name__ == "__main__":
    main()
