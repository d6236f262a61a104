#!/usr/bin/python3
"""One comparison run on the same data: eigenskill's eigenspace fits (exact, randomized, Krylov),
scikit-learn PCA(svd_solver='randomized') at its fastest OpenBLAS kernel and OpenCV's cv::PCA (when
built), each with its median time and the largest principal angle to the exact eigenspace; then the
ratios, and the memory-bandwidth bound.
usage: compare.py BUILD_DIR   (bench/compare.sh installs what it needs and calls this)"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np


def sklearn_fit(path, k, m):
    """Median of 5 fits of scikit-learn's randomized PCA on the k x m float32 patterns at path."""
    from sklearn.decomposition import PCA
    import time

    X = np.fromfile(path, dtype=np.float32).reshape(k, m)
    times = []
    for _ in range(5):
        t = time.perf_counter()
        pca = PCA(n_components=8, svd_solver="randomized", random_state=0).fit(X)
        times.append(time.perf_counter() - t)
    np.save(path + ".sklearn.npy", pca.components_)
    print(np.median(times) * 1e3)


if sys.argv[1] == "--sklearn":  # one measurement, in a process of its own (its OpenBLAS kernel)
    sklearn_fit(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    sys.exit()


def openblas_kernels():
    """The OpenBLAS kernels to measure scikit-learn with: the environment's (OPENBLAS_CORETYPE, or
    OpenBLAS's own choice), and the AVX-512 ones the CPU runs. An OpenBLAS older than the CPU falls
    back to an older kernel (Debian 12's 0.3.21 picks Haswell's AVX2 code on AVX-512 Zen 5); the
    fastest is reported, so that scikit-learn is measured at its best on every machine."""
    flags = open("/proc/cpuinfo").read().split()
    kernels = [os.environ.get("OPENBLAS_CORETYPE")]
    if "avx512bw" in flags:
        kernels.append("SkylakeX")
    if "avx512_bf16" in flags:
        kernels.append("Cooperlake")
    return list(dict.fromkeys(kernels))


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
    kernels = openblas_kernels()
    for shape in ("400x27648", "2000x76800"):  # after the C++ run: no thread contention
        k, m = map(int, shape.split("x"))
        path = f"{dump}/patterns_{k}x{m}.f32"
        best = None
        for kernel in kernels:
            kenv = dict(os.environ)
            kenv.pop("OPENBLAS_CORETYPE", None)
            if kernel:
                kenv["OPENBLAS_CORETYPE"] = kernel
            ms = float(subprocess.run([sys.executable, __file__, "--sklearn", path, str(k), str(m)], check=True,
                                      capture_output=True, text=True, env=kenv).stdout)
            print(f"  ({shape}: scikit-learn with OpenBLAS kernel {kernel or 'of its choice'}: {ms:.1f} ms)")
            if best is None or ms < best[0]:
                best = (ms, np.load(path + ".sklearn.npy"))
        X = np.fromfile(path, dtype=np.float32).reshape(k, m)
        r = {"sklearn randomized": (best[0], angle(exact_basis(X), best[1].T.astype(np.float64)))}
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
