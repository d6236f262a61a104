#!/usr/bin/env bash
# Every code block of docs/api.md, run as written: the ```cpp blocks compiled against the build
# tree with default flags and run on a recorded grasp dataset, the ```python blocks with the
# build tree's module.
set -euo pipefail
BUILD=$1 SRC=$2
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
/usr/bin/python3 - "$SRC/docs/api.md" "$T" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
for lang, ext in (("cpp", "cpp"), ("python", "py")):
    for i, block in enumerate(re.findall(r"```%s\n(.*?)```" % lang, text, re.S)):
        open(f"{sys.argv[2]}/{lang}_{i}.{ext}", "w").write(block)
PY
ls "$T"/cpp_*.cpp "$T"/python_*.py >/dev/null
"$BUILD/eigenskill" -q sim collect --scenario grasp --grid 5,5,5 --range-scale 0.5 --out "$T/data" >/dev/null
for f in "$T"/cpp_*.cpp; do
  g++ -std=c++20 -I"$SRC/include" $(pkg-config --cflags eigen3) "$f" -o "${f%.cpp}" -L"$BUILD" -leigenskill \
      -Wl,-rpath,"$BUILD"  # by hand, default flags
done
"$T/cpp_0" "$T/data" "$T/m.esk" | grep -q "validation RMS" || { echo "FAIL: train snippet"; exit 1; }
"$T/cpp_1" "$T/m.esk" "$T/data/$(grep -m1 "^image_" "$T/data/labels.csv" | cut -d, -f1)" || [ $? -eq 3 ] ||
  { echo "FAIL: loop snippet"; exit 1; }
"$T/cpp_2" "$T/m.esk" | grep -q "IF p1" || { echo "FAIL: rules snippet"; exit 1; }
for f in "$T"/python_*.py; do
  PYTHONPATH="$BUILD/python" /usr/bin/python3 "$f" >"$T/out.txt" || { echo "FAIL: $f"; cat "$T/out.txt"; exit 1; }
done
grep -q "move by\|refused" "$T/out.txt" || { echo "FAIL: python predict output"; cat "$T/out.txt"; exit 1; }
echo "ok: every snippet of docs/api.md runs"
