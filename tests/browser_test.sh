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
mkdir -p "$T/a" "$T/b"
# two models with the same file name must get figures of their own
"$E" -q train --data "$T/d" --components 3 --basis 5,4,4 --out "$T/a/m.esk" >/dev/null || fail train
"$E" -q train --data "$T/d" --components 4 --basis 5,4,4,3 --out "$T/b/m.esk" >/dev/null || fail train
"$E" -q experiment fig3 --out "$T/f3" >/dev/null || fail fig3
"$E" -q servo --model "$T/a/m.esk" --scenario grasp --trials 2 --trace "$T/servo" >/dev/null || [ $? -eq 3 ] || fail servo
mkdir -p "$T/empty"
"$E" report --out "$T/r0" --model "$T/a/m.esk" --experiments "$T/empty" >/dev/null 2>"$T/err0" && fail "an empty experiments folder was accepted"
grep -q "holds no results" "$T/err0" || fail "no reason for the refused folder: $(cat "$T/err0")"
"$E" report --out "$T/report" --model "$T/a/m.esk" --model "$T/b/m.esk" --experiments "$T/f3" --experiments "$T/servo" \
  >/dev/null || fail report
R="$T/report"
# A probe page loads the report in a frame, then writes what it found into its own DOM.
cat >"$R/probe.html" <<'HTML'
<!doctype html><html><body><iframe id=f src="index.html" width=1200 height=900></iframe><pre id=out>pending</pre>
<script>
document.getElementById('f').onload = () => setTimeout(() => {
  const doc = document.getElementById('f').contentDocument;
  const imgs = [...doc.images];
  const broken = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.getAttribute('src'));
  // every figure has a caption
  const uncaptioned = imgs.filter(i => { const f = i.closest('figure'); const c = f && f.querySelector('figcaption');
                                         return !(c && c.textContent.trim().length > 10); }).map(i => i.getAttribute('src'));
  // the two models' figures are distinct files
  const srcs = imgs.map(i => i.getAttribute('src'));
  const dup = srcs.filter((s, k) => srcs.indexOf(s) !== k);
  const m0 = srcs.filter(s => s.includes('model0_m_')).length, m1 = srcs.filter(s => s.includes('model1_m_')).length;
  document.getElementById('out').textContent = 'images=' + imgs.length + ' broken=' + JSON.stringify(broken) +
    ' uncaptioned=' + JSON.stringify(uncaptioned) + ' duplicates=' + JSON.stringify(dup) + ' models=' + m0 + ',' + m1;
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
[[ "$result" =~ images=([0-9]+)\ broken=\[\]\ uncaptioned=\[\]\ duplicates=\[\]\ models=([0-9]+),([0-9]+) ]] ||
  fail "broken, uncaptioned or shared figures, or the probe did not run: ${result:-no result}"
[ "${BASH_REMATCH[1]}" -ge 12 ] || fail "only ${BASH_REMATCH[1]} images in the report"
[ "${BASH_REMATCH[2]}" -ge 4 ] && [ "${BASH_REMATCH[3]}" -ge 4 ] || fail "each model needs its own figures: $result"
grep -q "servo trials" "$R/index.html" || fail "the servo trace folder is not in the report"
if grep -E 'CONSOLE.*(Uncaught|Error|error)' "$T/log1" "$T/log2"; then fail "console errors"; fi
test -s "$T/screenshot.png" || fail "no screenshot"
mkdir -p "$BUILD/test-artifacts" && cp "$T/screenshot.png" "$BUILD/test-artifacts/report-screenshot.png"
echo "ok: report renders in Chromium ($BUILD/test-artifacts/report-screenshot.png)"
