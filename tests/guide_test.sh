#!/usr/bin/env bash
# docs/robot-adapter.md's five commands, run as written (the block after the five-commands marker)
# from a fresh folder that has the build tree and the examples where the repository has them:
# a new user's path from a clone to a converged skill through the adapter protocol alone.
set -euo pipefail
BUILD=$(cd "$1" && pwd) SRC=$(cd "$2" && pwd)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
ln -s "$BUILD" "$T/build"
ln -s "$SRC/examples" "$T/examples"
/usr/bin/python3 - "$SRC/docs/robot-adapter.md" "$T/guide.sh" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
block = re.search(r"<!-- five-commands.*?-->\s*```sh\n(.*?)```", text, re.S)
assert block, "docs/robot-adapter.md: no five-commands block"
open(sys.argv[2], "w").write("set -e\n" + block.group(1))
PY
cd "$T"
SECONDS=0
bash guide.sh >out.txt 2>err.txt || { echo "FAIL: the guide's commands: $(tail -5 err.txt)"; exit 1; }
cat out.txt
grep -q "^559 frames in grasp_data" out.txt || { echo "FAIL: collect"; exit 1; }
grep -q "input: column 'image' takes 192x144 gray" out.txt || { echo "FAIL: inspect states the input"; exit 1; }
grep -q "would move" out.txt || { echo "FAIL: dry run"; exit 1; }
line=$(grep "success .*/30" out.txt)
ok=$(echo "$line" | sed -E 's/.*success ([0-9]+)\/30.*/\1/')
[ "$ok" -ge 29 ] || { echo "FAIL: $line"; exit 1; }
grep -q "^60 frames of grasp_check" out.txt || { echo "FAIL: the check set"; exit 1; }
! grep -q "gap:" out.txt || { echo "FAIL: the model's stated figures do not hold on random poses: $(grep gap: out.txt)"; exit 1; }
echo "ok: the five commands of docs/robot-adapter.md: $line (${SECONDS} s)"
