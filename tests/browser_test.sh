#!/usr/bin/env bash
# Opens the report's index.html in headless Chromium: every image must load (naturalWidth > 0)
# and the console must stay free of errors; saves a screenshot.
# usage: browser_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$1
E="$BUILD/eigenskill"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v chromium >/dev/null || fail "chromium is not installed (make test installs it: scripts/install-deps.sh browser)"
"$E" -q sim collect --scenario grasp --grid 3,3,3 --out "$T/d" >/dev/null || fail collect
"$E" -q train --data "$T/d" --components 3 --basis 5,4,4 --out "$T/m.esk" >/dev/null || fail train
"$E" -q experiment fig3 --out "$T/f3" >/dev/null || fail fig3
"$E" report --out "$T/report" --model "$T/m.esk" --experiments "$T/f3" >/dev/null || fail report
R="$T/report"
# A probe page loads the report in a frame, then writes what it found into its own DOM.
cat >"$R/probe.html" <<'HTML'
<!doctype html><html><body><iframe id=f src="index.html" width=1200 height=900></iframe><pre id=out>pending</pre>
<script>
document.getElementById('f').onload = () => setTimeout(() => {
  const doc = document.getElementById('f').contentDocument;
  const imgs = [...doc.images];
  const broken = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.getAttribute('src'));
  document.getElementById('out').textContent = 'images=' + imgs.length + ' broken=' + JSON.stringify(broken);
}, 500);
</script></body></html>
HTML
flags=(--headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking --disable-component-update
       --disable-sync --allow-file-access-from-files --enable-logging=stderr --v=0 --virtual-time-budget=5000)
chromium "${flags[@]}" --user-data-dir="$T/profile1" --dump-dom "file://$R/probe.html" >"$T/dom.html" 2>"$T/log1" ||
  fail "chromium failed: $(tail -5 "$T/log1")"
chromium "${flags[@]}" --user-data-dir="$T/profile2" --window-size=1200,2400 --screenshot="$T/screenshot.png" \
  "file://$R/index.html" >/dev/null 2>"$T/log2" || fail "screenshot failed: $(tail -5 "$T/log2")"
result=$(grep -o 'images=[0-9]* broken=[^<]*' "$T/dom.html")
echo "$result"
[[ "$result" =~ images=([0-9]+)\ broken=\[\] ]] || fail "broken images or probe did not run: ${result:-no result}"
[ "${BASH_REMATCH[1]}" -ge 5 ] || fail "only ${BASH_REMATCH[1]} images in the report"
if grep -E 'CONSOLE.*(Uncaught|Error|error)' "$T/log1" "$T/log2"; then fail "console errors"; fi
test -s "$T/screenshot.png" || fail "no screenshot"
mkdir -p "$BUILD/test-artifacts" && cp "$T/screenshot.png" "$BUILD/test-artifacts/report-screenshot.png"
echo "ok: report renders in Chromium ($BUILD/test-artifacts/report-screenshot.png)"
