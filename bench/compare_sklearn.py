#!/usr/bin/python3
"""scikit-learn PCA(svd_solver='randomized') on the benchmark data dumped by
`EIGENSKILL_BENCH_DUMP=DIR eigenskill_bench`: median fit time of 5 runs and the largest principal
angle to the exact eigenspace (numpy). usage: compare_sklearn.py DIR"""
import glob
import sys
import time

import numpy as np
from sklearn.decomposition import PCA

for path in sorted(glob.glob(sys.argv[1] + "/patterns_*.f32")):
    k, m = map(int, path.split("_")[-1][:-4].split("x"))
    X = np.fromfile(path, dtype=np.float32).reshape(k, m)
    times = []
    for _ in range(5):
        t = time.perf_counter()
        pca = PCA(n_components=8, svd_solver="randomized", random_state=0).fit(X)
        times.append(time.perf_counter() - t)
    Xc = (X - X.mean(axis=0)).astype(np.float64)
    w, v = np.linalg.eigh(Xc @ Xc.T)
    A = Xc.T @ v[:, ::-1][:, :8]
    A /= np.linalg.norm(A, axis=0)
    B = pca.components_.T.astype(np.float64)
    s = np.linalg.svd(B - A @ (A.T @ B), compute_uv=False).max()
    print(f"{k}x{m}: sklearn randomized median {np.median(times)*1e3:.1f} ms, largest principal angle {np.arcsin(min(s,1)):.2e} rad")
