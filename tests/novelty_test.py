#!/usr/bin/python3
"""The novelty experiment in the simulated cell (docs/novelty.md), against the issue's goals:
>= 98% of genuine held-out frames (camera noise, light jitter) accepted, >= 99% of every class of
frames no training frame resembles refused, and no closed loop moving on a refused frame.
A mirrored view of the mirror-symmetric hole scene is a genuine view of the mirrored pose; there
the test demands instead that the corrections the flipped frames got are those of that pose.
usage: novelty_test.py BUILD SCENARIO"""
import json
import subprocess
import sys

build, scenario = sys.argv[1], sys.argv[2]
out = subprocess.run([f"{build}/eigenskill", "experiment", "novelty", "--scenario", scenario, "--json"],
                     check=True, capture_output=True, text=True).stdout
j = json.loads(out)
fails = []
for c in j["classes"]:
    rate = c["refusal_rate"]
    print(f"{c['name']:16s} {100 * rate:5.1f}% refused ({c['by_residual']} by residual, {c['by_distance']} by distance)")
    if c["genuine"]:
        if rate > 0.02:
            fails.append(f"genuine frames refused {100 * rate:.1f}% > 2%")
    elif scenario == "hole" and c["name"] == "flipped":
        fa = j["flipped_accepted"]
        if fa["frames"] and not fa["error_from_mirrored_pose"] < 0.5 * fa["error_from_true_pose"]:
            fails.append(f"accepted flipped frames are not views of the mirrored pose: {fa}")
    elif rate < 0.99:
        fails.append(f"{c['name']}: refused {100 * rate:.1f}% < 99%")
if j["servo"]["moved_on_refused"] != 0:
    fails.append(f"the servo loop moved on a refused frame: {j['servo']}")
if not 0 <= j["novelty"]["false_refusal"] <= 0.03:
    fails.append(f"stated false-refusal rate {j['novelty']['false_refusal']} outside [0, 3%]")
for f in fails:
    print("FAIL:", f)
sys.exit(1 if fails else 0)
