#!/usr/bin/python3
"""Reads an eigenskill model file with numpy alone (docs/model-format.md) and prints a summary
as JSON: the header fields, the eigenvalues, whether the eigenvectors are orthonormal, the rules.
usage: read_model.py MODEL.esk"""
import json
import struct
import sys
import zlib

import numpy as np


def read_model(path):
    data = open(path, "rb").read()
    if data[:8] != b"ESKMODEL":
        raise ValueError("not an eigenskill model")
    version, tag, header_len = struct.unpack_from("<IIQ", data, 8)
    if tag != 0x01020304 or version not in (1, 2, 3, 4):
        raise ValueError(f"unsupported version {version} or byte order")
    (crc,) = struct.unpack_from("<I", data, len(data) - 4)
    if zlib.crc32(data[:-4]) & 0xFFFFFFFF != crc:
        raise ValueError("checksum mismatch")
    header = data[24:24 + header_len].decode()
    blob = 24 + header_len
    fields, arrays = {}, {}
    for line in header.splitlines():
        if not line:
            continue
        key, _, value = line.partition(" ")
        if key == "array":
            name, dtype, rows, cols, offset = value.split()
            dt = {"f64": "<f8", "f32": "<f4", "u8": "u1"}[dtype]
            n = int(rows) * int(cols)
            a = np.frombuffer(data, dtype=dt, count=n, offset=blob + int(offset))
            arrays[name] = a.reshape(int(cols), int(rows)).T  # stored column-major
        else:
            fields[key] = value
    return fields, arrays


if __name__ == "__main__":
    fields, arrays = read_model(sys.argv[1])
    out = {"fields": fields}
    if "eigenvectors" in arrays:
        A = arrays["eigenvectors"].astype(np.float64)
        out["eigenvalues"] = arrays["eigenvalues"].ravel().astype(float).tolist()
        out["orthonormal"] = bool(np.abs(A.T @ A - np.eye(A.shape[1])).max() < 1e-4)
    if "control_vertices" in arrays:
        out["rules"] = int(arrays["control_vertices"].shape[0])
    print(json.dumps(out))
