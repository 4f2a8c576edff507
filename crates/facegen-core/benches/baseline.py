#!/usr/bin/env python3
"""numpy baseline for benches/train.rs: the same HOSVD (Gram matrices of the unfoldings) and
the same per-frame product, on random data of the shapes given. Prints one JSON line."""
import json, sys, time
import numpy as np

persons, expressions, dim, rows, cols = (int(x) for x in sys.argv[1:6])
rng = np.random.default_rng(0)


def hosvd(t):
    p, x, d = t.shape
    m3 = t.reshape(p * x, d)                      # cells x coefficients
    g = m3 @ m3.T                                 # (PE x PE) Gram of the mode-3 unfolding
    g1 = np.einsum("aebe->ab", g.reshape(p, x, p, x))
    g2 = np.einsum("paqb->ab", g.reshape(p, x, p, x))
    _, s = np.linalg.eigh(g1)
    _, e = np.linalg.eigh(g2)
    lam, v = np.linalg.eigh(g)
    f = (m3.T @ v) / np.sqrt(np.maximum(lam, 1e-30))   # coefficient basis, d x PE
    core = np.einsum("pi,xj,pxk->ijk", s, e, (v * np.sqrt(np.maximum(lam, 0))).reshape(p, x, -1))
    return core, s, e, f


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


result = {"numpy": np.__version__}
for dtype in (np.float64, np.float32):
    name = np.dtype(dtype).name
    t = rng.standard_normal((persons, expressions, dim)).astype(dtype)
    result[f"hosvd_secs_{name}"] = best(lambda: hosvd(t), 5)
    b = rng.standard_normal((rows, cols)).astype(dtype)   # 3V x K
    psi = rng.standard_normal(cols).astype(dtype)
    base = rng.standard_normal(rows).astype(dtype)
    result[f"frame_secs_{name}"] = best(lambda: [base + b @ psi for _ in range(100)], 5) / 100
print(json.dumps(result))
