#!/usr/bin/env bash
# The C++ package: find_package(eigenskill) from the build tree and from a cmake --install
# prefix, consumers built with default flags (no build type, no -march) and with -O2
# -march=x86-64 against the -march=native library, each run; the installed command finds its scenes.
set -euo pipefail
BUILD=$1 SRC=$2
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
consume() {  # consume NAME PREFIX [CMAKE ARGS...]
  local name=$1 prefix=$2
  shift 2
  cmake -S "$SRC/examples/standalone" -B "$T/$name" -DCMAKE_PREFIX_PATH="$prefix" "$@" >/dev/null
  cmake --build "$T/$name" >/dev/null
  "$T/$name/consumer" "$T/$name.png" >/dev/null
  test -s "$T/$name.png"
  "$T/$name/consumer_sim" "$T/${name}_sim.png" >/dev/null
  test -s "$T/${name}_sim.png"
  echo "ok: consumer '$name' builds and runs"
}
# no RUNPATH entry may be empty (an empty entry is the current folder: a planted library would load)
for f in "$BUILD/eigenskill" "$BUILD"/libeigenskill*.so "$BUILD"/python/eigenskill/_eigenskill*.so; do
  [ -e "$f" ] || continue
  rp=$(readelf -d "$f" | sed -n 's/.*R\(UN\)\?PATH.*\[\(.*\)\]/\2/p')
  case ":$rp:" in *::*) [ -z "$rp" ] || { echo "FAIL: $f has an empty RUNPATH entry: [$rp]"; exit 1; } ;; esac
done
consume build-tree "$BUILD"                                   # default flags, from the build tree
cmake --install "$BUILD" --prefix "$T/prefix" >/dev/null
consume installed "$T/prefix"                                 # default flags, installed
consume installed-o2 "$T/prefix" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS="-O2 -march=x86-64"
# by hand, as the README says: the include folder, Eigen, -leigenskill — no private libraries, no defines
g++ -std=c++20 -I"$T/prefix/include" $(pkg-config --cflags eigen3) "$SRC/examples/01_eigenspace.cpp" -o "$T/by_hand" \
    -L"$T/prefix/lib" -leigenskill -Wl,-rpath,"$T/prefix/lib"
"$T/by_hand" "$T/by_hand.png" >/dev/null && test -s "$T/by_hand.png"
echo "ok: a consumer linked by hand with default flags runs"
test -x "$T/prefix/bin/eigenskill"
"$T/prefix/bin/eigenskill" sim view --scenario grasp --out "$T/v.png" >/dev/null  # installed scenes are found
test -s "$T/v.png"
echo "ok: installed package builds and runs"
