"""Raw matrix files shared with the C++ tests: int64 rows, int64 cols, float64 row-major."""
import numpy as np


def read(path):
    with open(path, "rb") as f:
        r, c = np.frombuffer(f.read(16), dtype=np.int64)
        return np.frombuffer(f.read(), dtype=np.float64).reshape(r, c)


def write(path, m):
    m = np.atleast_2d(np.asarray(m, dtype=np.float64))
    with open(path, "wb") as f:
        f.write(np.array(m.shape, dtype=np.int64).tobytes())
        f.write(np.ascontiguousarray(m).tobytes())
