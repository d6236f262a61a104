#!/usr/bin/env bash
# make demo: the main job end to end on the built-in simulated robot cell.
#   grasp (§4): collect → train (with a local scenario near the goal, §6) → servo;
#   hole search (§5): collect → train → servo (contact and insertion by force);
#   Table 1 (3/5/7 eigenvectors, knn, linear, image+F/T), the grasp experiment, Fig. 3, the report.
# Every closed loop stops on what the robot observes (the predicted correction inside the
# tolerance, and the force check in the hole); the simulator's true error only scores the stop.
set -euo pipefail
BUILD=${1:-build}
E="$BUILD/eigenskill"
OUT=${DEMO_OUT:-out/demo}
rm -rf "$OUT"
mkdir -p "$OUT"
step() { printf '\n== %s\n' "$*"; }
t0=$(date +%s)

step "grasp: record 343 hand-camera images on a 7×7×7 grid over x, y, θ, and 216 more on a 6×6×6 grid near the goal"
"$E" sim collect --scenario grasp --grid 7,7,7 --grid 6,6,6@0.25 --out "$OUT/grasp_data"
step "grasp: train PCA (5 eigenvectors) + B-spline fuzzy controller 11×7×7×5×5, and a local scenario near the goal"
"$E" train --data "$OUT/grasp_data" --out "$OUT/grasp.esk" --components 5 --basis 11,7,7,5,5 --scenarios 0.25
step "grasp: closed loop from 8 random displacements"
"$E" servo --model "$OUT/grasp.esk" --scenario grasp --trials 8 --trace "$OUT/grasp_servo" || [ $? -eq 3 ]  # 3: a trial did not converge

step "hole: record 400 region-of-interest images through the hole (20×20 grid over ±4 mm) with wrist F/T"
"$E" sim collect --scenario hole --out "$OUT/hole_data"
step "hole: train with 7 eigenvectors, grid 11×7×7×5×5×3×3"
"$E" train --data "$OUT/hole_data" --out "$OUT/hole.esk" --components 7 --basis 11,7,7,5,5,3,3
"$E" inspect --model "$OUT/hole.esk" | head -16
step "hole: closed loop from 8 random displacements (contact by force, insertion confirmed by force)"
"$E" servo --model "$OUT/hole.esk" --scenario hole --trials 8 --trace "$OUT/hole_servo" || [ $? -eq 3 ]

step "Table 1: correction steps for 3, 5 and 7 eigenvectors (and knn, linear, image + force/torque)"
"$E" experiment table1 --trials 4 --out "$OUT/table1"
step "Grasp experiment: local scenario vs one model vs knn vs linear, starts within and 1.5× beyond the training range"
"$E" experiment grasp --trials 10 --out "$OUT/grasp"
step "Fig. 3: sin(2πx²) with and without knot adaptation"
"$E" experiment fig3 --out "$OUT/fig3"

step "report"
"$E" report --out "$OUT/report" --model "$OUT/hole.esk" --model "$OUT/grasp.esk" \
  --experiments "$OUT/fig3" --experiments "$OUT/table1" --experiments "$OUT/grasp" \
  --experiments "$OUT/grasp_servo" --experiments "$OUT/hole_servo"
printf '\ndemo finished in %s s\n' $(( $(date +%s) - t0 ))
