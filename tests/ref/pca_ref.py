#!/usr/bin/python3
"""Independent PCA reference: scikit-learn PCA (full SVD) and numpy SVD.
usage: pca_ref.py X.bin n OUTDIR  -> OUTDIR/{sk_vecs,sk_vals,np_vecs,np_vals}.bin"""
import sys
import numpy as np
from matrix_io import read, write
from sklearn.decomposition import PCA


X = read(sys.argv[1])
n = int(sys.argv[2])
out = sys.argv[3]
pca = PCA(n_components=n, svd_solver="full").fit(X)
write(f"{out}/sk_vecs.bin", pca.components_.T)
write(f"{out}/sk_vals.bin", pca.explained_variance_.reshape(-1, 1))
Xc = X - X.mean(axis=0)
_, s, vt = np.linalg.svd(Xc, full_matrices=False)
write(f"{out}/np_vecs.bin", vt[:n].T)
write(f"{out}/np_vals.bin", (s[:n] ** 2 / (X.shape[0] - 1)).reshape(-1, 1))
