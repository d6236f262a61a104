#!/usr/bin/env bash
# eigenskill vs scikit-learn vs OpenCV on the same data, in one run, with ratios (issue 15).
# usage: bench/compare.sh [BUILD]   — builds the benchmarks first; installs Debian's OpenBLAS so that
# numpy/scikit-learn are measured at their best (without it they run on the reference BLAS).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
bash scripts/install-deps.sh test
if [ "$(id -u)" -eq 0 ] && ! dpkg-query -W -f='${Status}' libopencv-core-dev 2>/dev/null | grep -q "ok installed"; then
  apt-get install -y -qq --no-install-recommends libopencv-core-dev >/dev/null || echo "compare: no OpenCV (optional)" >&2
fi
[ -f "$BUILD/CMakeCache.txt" ] || cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake "$BUILD" >/dev/null  # picks up OpenCV if it was just installed
cmake --build "$BUILD" -j "$(nproc)" --target eigenskill_bench >/dev/null
cmake --build "$BUILD" -j "$(nproc)" --target eigenskill_bench_opencv >/dev/null 2>&1 || true
exec /usr/bin/python3 bench/compare.py "$BUILD"
