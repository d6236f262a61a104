#!/usr/bin/python3
"""examples/06_camera_adapter.py end to end (issue 30, item 5): a webcam-like source — a colour
320×240 video, MJPG-compressed, made here by shifting a texture as a camera on a moving arm would
see it — drives `collect --robot` with a manual arm, `train --resize` takes its frames as they come,
and `servo --dry-run` through the same adapter predicts the move back to the goal of new poses.
usage: camera_adapter_test.py BUILD_DIR"""
import atexit
import json
import os
import shutil
import subprocess
import sys
import tempfile

import cv2
import numpy as np

BUILD = sys.argv[1]
SRC = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
E = os.path.join(BUILD, "eigenskill")
T = tempfile.mkdtemp(prefix="eigenskill_camera_test_")
atexit.register(shutil.rmtree, T, True)
PX_PER_MM = 3.0
R = 10.0  # ±mm on x and y

rng = np.random.default_rng(6)
texture = cv2.GaussianBlur(rng.uniform(0, 255, (480, 640, 3)).astype(np.float32), (0, 0), 6)
texture = cv2.normalize(texture, None, 20, 235, cv2.NORM_MINMAX)


def view(d):
    """The camera's frame with the arm displaced by d = (x, y) mm: the scene moves the other way."""
    m = np.float32([[1, 0, -160 + PX_PER_MM * d[0]], [0, 1, -120 + PX_PER_MM * d[1]]])
    return cv2.warpAffine(texture, m, (320, 240), flags=cv2.INTER_LINEAR).astype(np.uint8)


def video(path, poses):
    w = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 10, (320, 240))
    assert w.isOpened(), "OpenCV cannot write an MJPG video"
    for d in poses:
        w.write(view(d))
    w.release()


def run(*args, ok=(0,)):
    r = subprocess.run([E, "-q", *args], capture_output=True, text=True, timeout=300)
    if r.returncode not in ok:
        sys.exit(f"FAIL: eigenskill {' '.join(args)} exited {r.returncode}: {r.stderr}")
    return r.stdout


# the collect session senses the goal, then each pose of the design (the last axis fastest), then the goal again
grid = [(x, y) for x in np.linspace(-R, R, 7) for y in np.linspace(-R, R, 7)]
video(f"{T}/training.avi", [(0, 0)] + grid + [(0, 0)])
adapter = f"/usr/bin/python3 {SRC}/examples/06_camera_adapter.py --no-wait --folder {T}"
run("collect", "--out", f"{T}/data", "--dof", "x,y", "--range", f"{R},{R}", "--grid", "7,7",
    "--robot", f"{adapter} --video {T}/training.avi")
run("train", "--data", f"{T}/data", "--resize", "80x60", "--components", "4", "--out", f"{T}/skill.esk")
info = json.loads(run("inspect", "--model", f"{T}/skill.esk", "--json"))
assert info["image_inputs"][0]["width"] == 320 and info["image_inputs"][0]["channels"] == 3, info["image_inputs"]
assert info["image_modalities"][0]["resize"] == "80x60", info["image_modalities"]

# five new poses between the grid points: one frame each, one dry-run trial each
starts = rng.uniform(-4.5, 4.5, (5, 2))
video(f"{T}/test.avi", starts)
out = json.loads(run("servo", "--model", f"{T}/skill.esk", "--tolerance", "0.5,0.5", "--trials", "5", "--dry-run",
                     "--json", "--robot", f"{adapter} --video {T}/test.avi"))
worst = 0
for d, t in zip(starts, out["trials"]):
    assert t["stop"] == "dry_run", t
    err = np.abs(np.array(t["would_move"]) + d)  # the move back to the goal is −d
    worst = max(worst, err.max())
    print(f"pose {d[0]:+.2f},{d[1]:+.2f} mm → would move {t['would_move'][0]:+.2f},{t['would_move'][1]:+.2f}; error {err.max():.2f} mm")
assert worst < 1.0, f"the predicted move back is off by {worst:.2f} mm"
print(f"PASS: camera adapter → collect (49 frames) → train --resize 80x60 → servo --dry-run: worst error {worst:.2f} mm")
