#!/usr/bin/env bash
# End-to-end checks of the eigenskill command. usage: cli_test.sh BUILD_DIR SOURCE_DIR CASE
set -uo pipefail
E="$1/eigenskill"
SRC="$2"
CASE="$3"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
expect_exit() {  # expect_exit CODE PATTERN command...
  local code=$1 pattern=$2; shift 2
  "$@" >"$T/out" 2>"$T/err"; local rc=$?
  [ "$rc" -eq "$code" ] || fail "'$*' exited $rc, expected $code: $(cat "$T/err")"
  [ -z "$pattern" ] || grep -q -- "$pattern" "$T/err" "$T/out" || fail "'$*': no '$pattern' in: $(cat "$T/err" "$T/out")"
}
py() { /usr/bin/python3 -c "$@"; }
servo() { "$E" servo "$@"; local rc=$?; [ "$rc" -eq 0 ] || [ "$rc" -eq 3 ]; }  # 3: some trial did not converge

numeric_csv() {
  py "
import math
with open('$T/f.csv','w') as f:
    f.write('x,y\n')
    for i in range(200): f.write(f'{i/199},{math.sin(2*math.pi*(i/199)**2)}\n')"
}

case "$CASE" in
help)
  expect_exit 0 "eigenskill" "$E" --help
  expect_exit 0 "eigenskill 0" "$E" --version
  commands=(train predict serve evaluate inspect servo collect report)
  if "$E" --help | grep -qE '^ +sim +'; then
    commands+=(experiment "sim collect" "sim view")
  else  # built with -DEIGENSKILL_SIM=OFF: the simulator's commands are absent, not broken
    expect_exit 2 "built without it (-DEIGENSKILL_SIM=OFF)" "$E" sim collect --out "$T/d"
    expect_exit 2 "built without it" "$E" experiment fig3
    expect_exit 2 "without the simulator" "$E" servo --model "$T/none.esk"
  fi
  for s in "${commands[@]}"; do
    # shellcheck disable=SC2086
    expect_exit 0 "Usage" "$E" $s --help
  done ;;
bad_usage)
  expect_exit 2 "required" "$E" train --out "$T/m.esk"
  expect_exit 2 "not expected" "$E" train --data x --out y --frobnicate
  expect_exit 2 "cannot open" "$E" train --data "$T/nowhere" --out "$T/m.esk"
  printf 'x,y\n1,2\n3,oops\n' >"$T/bad.csv"
  expect_exit 2 "bad.csv:3" "$E" train --data "$T/bad.csv" --inputs x --components 0 --out "$T/m.esk"
  [ ! -e "$T/m.esk" ] || fail "a model was written despite the error"
  numeric_csv
  expect_exit 2 "basis" "$E" train --data "$T/f.csv" --inputs x --components 0 --basis 2 --out "$T/m.esk"
  expect_exit 2 "no numeric column 'z'" "$E" train --data "$T/f.csv" --inputs z --components 0 --out "$T/m.esk"
  expect_exit 2 "is not one of bspline, knn, linear" "$E" train --data "$T/f.csv" --inputs x --components 0 --controller svm --out "$T/m.esk"
  expect_exit 0 "" "$E" train --data "$T/f.csv" --inputs x --components 0 --basis 11 --out "$T/m.esk"
  head -c 300 "$T/m.esk" >"$T/trunc.esk"
  expect_exit 2 "truncated\|checksum" "$E" inspect --model "$T/trunc.esk"
  cp "$T/m.esk" "$T/flip.esk"
  printf '\x55' | dd of="$T/flip.esk" bs=1 seek=200 conv=notrunc 2>/dev/null
  expect_exit 2 "checksum" "$E" inspect --model "$T/flip.esk"
  expect_exit 2 "wrong magic" "$E" inspect --model "$T/f.csv"
  expect_exit 2 "cannot open" "$E" inspect --model "$T/none.esk"
  expect_exit 2 "use fig3, table1 or grasp\|not in" "$E" experiment table9
  expect_exit 2 "is not a finite number" "$E" predict --model "$T/m.esk" --values abc
  # a user scene: the camera, moved body and sensors are named on the command line
  expect_exit 2 "not found" "$E" sim view --scene "$T/none.xml" --out "$T/v.png"
  expect_exit 2 "no force sensor named 'nope'" "$E" sim view --scene "$SRC/data/scenes/grasp.xml" --force-sensor nope --out "$T/v.png"
  expect_exit 2 "no camera named 'eye'" "$E" sim view --scene "$SRC/data/scenes/grasp.xml" --camera eye --out "$T/v.png"
  expect_exit 0 "192x144" "$E" sim view --scene "$SRC/data/scenes/grasp.xml" --body hand --camera handcam \
    --force-sensor wrist_force --torque-sensor wrist_torque --displacement 3,0,5 --out "$T/v.png"
  [ -s "$T/v.png" ] || fail "no image from the user scene" ;;
numeric_csv)
  numeric_csv
  "$E" -q train --data "$T/f.csv" --inputs x --components 0 --basis 11 --adapt-knots --smoothness 1e-6 --out "$T/m.esk" || fail "train"
  "$E" evaluate --model "$T/m.esk" --data "$T/f.csv" --json >"$T/ev.json" || fail "evaluate"
  py "
import json; j=json.load(open('$T/ev.json'))
assert set(j['outputs']) == {'y'}, j
assert j['outputs']['y']['rms'] < 2e-3, j" || fail "evaluate --json: $(cat "$T/ev.json")"
  "$E" predict --model "$T/m.esk" --values 0.5 --json >"$T/p.json" || fail "predict"
  py "
import json, math; j=json.load(open('$T/p.json'))[0]
assert abs(j['action']['y'] - math.sin(2*math.pi*0.25)) < 1e-2, j
assert j['status'] == 'ok'" || fail "predict: $(cat "$T/p.json")"
  "$E" predict --model "$T/m.esk" --values 7 --json | grep -q outside_trained_region || fail "clamped input not reported"
  "$E" inspect --model "$T/m.esk" --rules --max-rules 3 | grep -q "IF x IS X1_0 THEN y IS" || fail "rules" ;;
fig3)
  "$E" experiment fig3 --json >"$T/f3.json" || fail "fig3"
  py "
import json; j=json.load(open('$T/f3.json'))
assert abs(j['b_zero']['rms'] - 0.6420) < 1e-3, j['b_zero']
assert j['c_gd']['rms'] <= 1.01 * 5.400e-3, j['c_gd']          # (c) within 1% of the scipy LSQ optimum
assert j['d_gd_adapt']['rms'] <= 1.6e-3, j['d_gd_adapt']        # (d) the goal
for s in j['sweep']:
    assert s['gain'] >= 3, s                                    # >= 3x for N = 7, 9, 11, 15, 21
" || fail "fig3 goals: $(head -c 2000 "$T/f3.json")" ;;
model_numpy)
  # docs/model-format.md: the file is readable from numpy without the library
  "$E" -q sim collect --scenario grasp --grid 3,3,3 --out "$T/d" >/dev/null || fail "collect"
  "$E" -q train --data "$T/d" --components 3 --basis 5,4,4 --out "$T/m.esk" >/dev/null || fail "train"
  "$E" inspect --model "$T/m.esk" --json >"$T/i.json" || fail "inspect"
  /usr/bin/python3 "$SRC/scripts/read_model.py" "$T/m.esk" >"$T/np.json" || fail "numpy reader"
  py "
import json; a=json.load(open('$T/i.json')); b=json.load(open('$T/np.json'))
ev=a['eigenspace']['eigenvalues']
assert len(ev) == len(b['eigenvalues']) and all(abs(x-y) <= 1e-6*abs(x) for x,y in zip(ev, b['eigenvalues'])), (ev, b)
assert b['orthonormal'] and b['rules'] == a['rules'], b" || fail "numpy reading: $(cat "$T/np.json")" ;;
table1_quick)
  "$E" experiment table1 --quick --json --out "$T/t1" >"$T/t1.json" || fail "table1"
  py "
import json; j=json.load(open('$T/t1.json'))
names=[v['name'] for v in j['variants']]
assert any('7 EV' in n for n in names) and any('knn' in n for n in names) and any('F/T' in n for n in names), names
assert len(j['directions']) == 8
seven=[v for v in j['variants'] if v['name'].startswith('7 EV')][0]
rate=sum(c['success_rate'] for c in seven['cells'])/8
assert rate >= 0.75, seven" || fail "table1: $(head -c 3000 "$T/t1.json")"
  [ -f "$T/t1/fig12_trace.csv" ] && [ -f "$T/t1/fig12_trace_strip.png" ] || fail "no Fig. 12 trace" ;;
grasp_quick)
  # the grasp experiment states each model's own figures against frames at random poses it was not trained on
  "$E" -q experiment grasp --quick --json --out "$T/g1" >"$T/g1.json" || fail "grasp"
  py "
import json; j=json.load(open('$T/g1.json'))
assert j['experiment'] == 'grasp'
for v in j['variants']:
    o = v['offgrid']
    assert o['frames'] == 30 and len(o['rms']) == 3 and len(o['stated_rms']) == 3, v
    assert 0 <= o['refused'] <= 1 and 0 <= o['stated_refused'] <= 1, o
by = {v['name']: v['offgrid']['rms'] for v in j['variants']}
b = [r for n, r in by.items() if 'bspline, one model' in n][0]; l = [r for n, r in by.items() if 'linear' in n][0]
assert b[0] < l[0] and b[1] < l[1], by" || fail "grasp: $(head -c 3000 "$T/g1.json")"
  [ -f "$T/g1/grasp.json" ] && [ -d "$T/g1/grasp_offgrid" ] || fail "grasp: no grasp.json or off-grid frames in --out" ;;
dof_quick)
  # 3, 4 and 6 axes with the defaults, each against its own stated figures; and in the report
  "$E" -q experiment dof --quick --json --out "$T/d" >"$T/d.json" || fail "dof"
  py "
import json; j=json.load(open('$T/d.json'))
assert j['experiment'] == 'dof' and [len(c['outputs']) for c in j['cases']] == [3, 4, 6], j
three, four, six = j['cases']
assert three['check_frames'] > 0 and four['check_frames'] > 0 and six['check_frames'] == 0, j  # beside grids only
assert 'check frames' in four['validation_source'] and 'fold' in six['validation_source'], j
for c in j['cases']:
    o = c['offgrid']
    assert o['frames'] == 30 and len(o['rms']) == len(c['outputs']) == len(o['stated_rms']), c
    for m, s in zip(o['rms'], o['stated_rms']):
        assert 0.5 < m / s < 2, (c['outputs'], o)   # the stated figure is the error new poses get, roughly
    assert abs(o['refused'] - o['stated_refused']) <= 0.1, o
    assert c['servo']['trials'] == 10, c['servo']
assert three['servo']['success_rate'] >= 0.8 and three['servo']['false_stops'] == 0, three['servo']" ||
    fail "dof: $(head -c 3000 "$T/d.json")"
  [ -f "$T/d/dof.json" ] && [ -f "$T/d/dof4/model.esk" ] || fail "dof: no dof.json or models in --out"
  "$E" -q report --experiments "$T/d" --out "$T/r" >/dev/null || fail "report of dof"
  grep -q "Degrees of freedom" "$T/r/index.html" && ls "$T/r"/figures/*dof_honesty.png >/dev/null || fail "report: no dof section" ;;
servo_grasp)
  # the grasp skill with a local scenario near the goal (§6): the loop stops on its prediction
  "$E" -q sim collect --scenario grasp --grid 7,7,7 --grid 6,6,6@0.25 --out "$T/g" >/dev/null || fail "collect"
  "$E" -q train --data "$T/g" --components 5 --basis 11,7,7,5,5 --scenarios 0.25 --out "$T/g.esk" >/dev/null || fail "train"
  "$E" inspect --model "$T/g.esk" --json >"$T/i.json" || fail "inspect"
  py "
import json; j=json.load(open('$T/i.json')); assert len(j['scenarios']) == 1 and j['scenarios'][0]['frames'] >= 216, j['scenarios']"
  servo --model "$T/g.esk" --scenario grasp --trials 8 --json >"$T/s.json" || fail "servo"
  py "
import json; j=json.load(open('$T/s.json'))
assert j['success_rate'] >= 0.875 and j['false_stops'] <= 1, j
for t in j['trials']:
    assert t['stop'] in ('converged', 'step_limit', 'unfamiliar'), t
    # a false stop only at the tolerance's edge (the prediction inside 0.5, the truth just outside)
    assert not t['false_stop'] or max(abs(e) for e in t['true_error']) <= 0.55, t" || fail "grasp servo: $(head -c 3000 "$T/s.json")"
  expect_exit 2 "not the hole scenario" "$E" servo --model "$T/g.esk" --scenario hole --trials 1 ;;
servo_depth)
  # #14: four degrees of freedom (depth too) in the grasp cell; servo takes the axes from the model
  "$E" -q sim collect --scenario grasp --dof x,y,z,theta --range 10,10,10,15 --grid 5,5,5,5 --out "$T/d" >/dev/null || fail "collect"
  head -3 "$T/d/labels.csv" | grep -q "^# outputs: dx,dy,dz,dth" || fail "labels: $(head -3 "$T/d/labels.csv")"
  # beside the 625-pose grid, 64 check frames at Sobol poses: train states its figures on them
  [ "$(grep -vc '^#' "$T/d/check/labels.csv")" = 65 ] || fail "check frames: $(ls "$T/d/check" | head -3)"
  "$E" -q train --data "$T/d" --components 7 --basis 7,5,5,3,3,3,3 --out "$T/d.esk" --json >"$T/t.json" || fail "train"
  "$E" -q train --data "$T/d" --check none --components 7 --basis 7,5,5,3,3,3,3 --out "$T/f.esk" --json >"$T/f.json" || fail "train"
  py "
import json; t=json.load(open('$T/t.json')); f=json.load(open('$T/f.json'))
assert t['fit']['validation_frames'] == 64 and t['novelty']['check_frames'] == 64, t
assert 'check frames' in t['fit']['validation_source'] and t['fit']['validation_rms'], t
assert f['fit']['validation_frames'] == 0 and f['fit']['validation_folds'] == 5, f" || fail "check set: $(head -c 2000 "$T/t.json")"
  servo --model "$T/d.esk" --range 10,10,10,15 --stop-fraction 0.5 --trials 8 --json >"$T/s.json" || fail "servo"
  py "
import json; j=json.load(open('$T/s.json'))
assert j['outputs'] == ['dx', 'dy', 'dz', 'dth'] and j['units'] == ['mm', 'mm', 'mm', 'deg'], j
assert j['success_rate'] >= 0.75 and j['false_stops'] <= 1, j
for t in j['trials']: assert len(t['start']) == 4 and max(abs(t['start'][2]), 0) <= 8, t" || fail "depth servo: $(head -c 3000 "$T/s.json")"
  expect_exit 2 "--dof.*'q' is not an axis" "$E" sim collect --scenario grasp --dof x,q --out "$T/bad"
  expect_exit 2 "--range.*one per axis" "$E" sim collect --scenario grasp --dof x,y --range 1 --out "$T/bad"
  expect_exit 2 "hole scenario moves" "$E" sim collect --scenario hole --dof x,y,z --out "$T/bad" ;;
robot_adapter)
  # the robot path end to end: the example adapter drives the simulated cell over the line protocol
  "$E" -q sim collect --scenario grasp --grid 6,6,6 --range-scale 0.25 --out "$T/g" >/dev/null || fail "collect"
  "$E" -q train --data "$T/g" --basis 9,7,7,5,5 --out "$T/g.esk" >/dev/null || fail "train"
  ADAPTER="PYTHONPATH=$1/python /usr/bin/python3 $SRC/examples/05_robot_adapter.py grasp 0.2"
  servo --model "$T/g.esk" --tolerance 0.5,0.5,0.5 --trials 4 --robot "$ADAPTER" --trace "$T/tr" --json >"$T/r.json" ||
    fail "servo --robot: $(cat "$T/r.json")"
  py "
import json; j=json.load(open('$T/r.json'))
assert j['scenario'] == 'robot' and len(j['trials']) == 4, j
assert j['success_rate'] >= 0.75 and j['false_stops'] == 0, j
for t in j['trials']:
    assert t['true_error'] is not None and len(t['start']) == 3, t   # the adapter advertised truth
" || fail "robot trials: $(head -c 2000 "$T/r.json")"
  [ -f "$T/tr/trial_000.csv" ] && [ -f "$T/tr/trial_000_strip.png" ] && [ -f "$T/tr/servo.json" ] || fail "no robot traces"
  # a robot program that fails or says nothing is reported, not waited for forever
  expect_exit 4 "answered 'nonsense' to hello" "$E" servo --model "$T/g.esk" --tolerance 0.5,0.5,0.5 --robot "echo nonsense"
  expect_exit 4 "ended without answering" "$E" servo --model "$T/g.esk" --tolerance 0.5,0.5,0.5 --robot "true"
  expect_exit 4 "no answer to 'hello" "$E" servo --model "$T/g.esk" --tolerance 0.5,0.5,0.5 --robot "sleep 5" --robot-timeout 0.5
  expect_exit 2 "give --tolerance" "$E" servo --model "$T/g.esk" --robot "$ADAPTER"
  # the same loop in a user's MJCF scene (here a copy of the built-in one under another name)
  cp "$SRC/data/scenes/grasp.xml" "$T/my_scene.xml"
  servo --model "$T/g.esk" --scene "$T/my_scene.xml" --camera handcam --body hand --range-scale 0.2 --trials 3 --json \
    >"$T/s.json" || fail "servo --scene"
  py "
import json; j=json.load(open('$T/s.json')); assert j['success_rate'] >= 0.66 and j['false_stops'] == 0, j" ||
    fail "user scene: $(head -c 2000 "$T/s.json")" ;;
*) fail "unknown case $CASE" ;;
esac
echo "ok: $CASE"
