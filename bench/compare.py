#!/usr/bin/python3
"""One comparison run on the same data: eigenskill's eigenspace fits (exact, randomized), scikit-learn
PCA(svd_solver='randomized') and OpenCV's cv::PCA (when built), each with its median time and the
largest principal angle to the exact eigenspace; then the ratios, and the memory-bandwidth bound.
usage: compare.py BUILD_DIR   (bench/compare.sh installs what it needs and calls this)"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

build = sys.argv[1]
bench = os.path.join(build, "bench", "eigenskill_bench")
cv_bench = os.path.join(build, "bench", "eigenskill_bench_opencv")


def run_bench(exe, flt, env=None):
    out = subprocess.run([exe, f"--benchmark_filter={flt}", "--benchmark_format=json"], check=True,
                         capture_output=True, text=True, env=env).stdout
    return {b["name"].split("/min_time")[0].split("/iterations")[0]: b for b in json.loads(out)["benchmarks"]}


def exact_basis(X, n=8):
    Xc = (X - X.mean(axis=0)).astype(np.float64)
    _, v = np.linalg.eigh(Xc @ Xc.T)
    A = Xc.T @ v[:, ::-1][:, :n]
    return A / np.linalg.norm(A, axis=0)


def angle(A, B):
    s = np.linalg.svd(B - A @ (A.T @ B), compute_uv=False).max()
    return float(np.arcsin(min(s, 1.0)))


with tempfile.TemporaryDirectory() as dump:
    env = dict(os.environ, EIGENSKILL_BENCH_DUMP=dump)
    es = run_bench(bench, "BM_Fit/(exact|randomized|krylov)_[0-9]|BM_ReadBandwidth|BM_StreamTriad", env)
    rows = {}
    from sklearn.decomposition import PCA  # noqa: E402  (after the C++ run: no thread contention)
    import time  # noqa: E402

    for shape in ("400x27648", "2000x76800"):
        k, m = map(int, shape.split("x"))
        X = np.fromfile(f"{dump}/patterns_{k}x{m}.f32", dtype=np.float32).reshape(k, m)
        times = []
        for _ in range(5):
            t = time.perf_counter()
            pca = PCA(n_components=8, svd_solver="randomized", random_state=0).fit(X)
            times.append(time.perf_counter() - t)
        r = {"sklearn randomized": (np.median(times) * 1e3, angle(exact_basis(X), pca.components_.T.astype(np.float64)))}
        for solver in ("exact", "randomized", "krylov"):
            b = es[f"BM_Fit/{solver}_{shape}"]
            r[f"eigenskill {solver}"] = (b["real_time"], b["angle_rad"])
        rows[shape] = (r, X.nbytes)
cv = {}
if os.path.exists(cv_bench):
    for name, b in run_bench(cv_bench, "BM_cvPCA/").items():
        cv["400x27648" if "400/" in name else "2000x76800"] = b["real_time"]
bw = es["BM_ReadBandwidth/268435456"]["bytes_per_second"]
print(f"machine: {os.cpu_count()} cores; read bandwidth from memory {bw / 1e9:.1f} GB/s "
      f"(L2-sized buffer {es['BM_ReadBandwidth/906240']['bytes_per_second'] / 1e9:.0f} GB/s), "
      f"STREAM triad {es['BM_StreamTriad']['bytes_per_second'] / 1e9:.1f} GB/s")
for shape, (r, nbytes) in rows.items():
    if shape in cv:
        r["OpenCV cv::PCA"] = (cv[shape], float("nan"))
    ref = r["sklearn randomized"][0]
    print(f"\neigenspace fit, {shape} float32, n = 8 (medians; angle = largest principal angle to the exact eigenspace)")
    for name, (ms, ang) in r.items():
        a = f"{ang:.1e} rad" if ang == ang else "   —    "
        print(f"  {name:<22} {ms:9.1f} ms   {a}   {ref / ms:5.2f}× scikit-learn's speed")
    print(f"  one read of the data at the memory bandwidth: {nbytes / bw * 1e3:.1f} ms")
