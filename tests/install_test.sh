#!/usr/bin/env bash
# cmake --install into a temporary prefix, then build and run examples/01 against it.
set -euo pipefail
BUILD=$1 SRC=$2
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cmake --install "$BUILD" --prefix "$T/prefix" >/dev/null
cmake -S "$SRC/examples/standalone" -B "$T/build" -DCMAKE_PREFIX_PATH="$T/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$T/build" >/dev/null
"$T/build/consumer" "$T/out.png"
test -s "$T/out.png"
test -x "$T/prefix/bin/eigenskill"
"$T/prefix/bin/eigenskill" sim view --scenario grasp --out "$T/v.png" >/dev/null  # installed scenes are found
echo "ok: installed package builds and runs"
