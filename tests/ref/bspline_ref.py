#!/usr/bin/python3
"""Independent B-spline reference: scipy.interpolate.BSpline basis values and a least-squares fit.
usage: bspline_ref.py knots.bin order x.bin OUTDIR -> OUTDIR/basis.bin (len(x) × count)"""
import sys
import numpy as np
from matrix_io import read, write
from scipy.interpolate import BSpline


t = read(sys.argv[1]).ravel()
k = int(sys.argv[2]) - 1  # scipy uses the degree
x = read(sys.argv[3]).ravel()
count = len(t) - k - 1
B = np.zeros((len(x), count))
for i in range(count):
    c = np.zeros(count)
    c[i] = 1.0
    B[:, i] = BSpline(t, c, k, extrapolate=False)(x)
B = np.nan_to_num(B)
# scipy leaves the right end point at 0; the clamped basis there is the last function = 1
B[x == t[-1], :] = 0.0
B[x == t[-1], -1] = 1.0
write(f"{sys.argv[4]}/basis.bin", B)
