#!/usr/bin/python3
"""Writes a streaming benchmark dataset into the current folder: 10,000 PGM frames of 640×480
(a blob displaced by dx, dy plus texture and noise) and labels.csv."""
import numpy as np, os
rng = np.random.default_rng(1)
W, H, K = 640, 480, 10000
yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
with open('labels.csv', 'w') as f:
    f.write('image,dx,dy\n')
    for i in range(K):
        dx, dy = rng.uniform(-1, 1, 2)
        img = 90 + 120 * np.exp(-(((xx - 320 - 40 * dx) / 120) ** 2 + ((yy - 240 - 40 * dy) / 60) ** 2)) + 10 * np.sin(0.05 * xx)
        img += rng.normal(0, 2, img.shape)
        name = f'f{i:05d}.pgm'
        with open(name, 'wb') as g:
            g.write(b'P5\n640 480\n255\n')
            g.write(np.clip(img, 0, 255).astype(np.uint8).tobytes())
        f.write(f'{name},{-dx},{-dy}\n')
