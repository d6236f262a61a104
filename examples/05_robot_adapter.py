#!/usr/bin/python3
"""05 — a robot adapter: the program that `eigenskill servo --robot CMD` runs and talks to over the
line protocol of docs/robot-adapter.md. This one drives the built-in simulated cell, so the whole
path is tested without a robot; for a real robot, replace the four marked places with your camera
and your arm's driver.

usage (as the robot of a servo run):
  eigenskill servo --model grasp.esk --tolerance 0.5,0.5,0.5 --trials 5 \\
      --robot 'PYTHONPATH=build/python /usr/bin/python3 examples/05_robot_adapter.py grasp 0.2'
arguments: SCENARIO (grasp | hole), START_RANGE (the fraction of the training range trials start in),
SEED"""
import os
import sys
import tempfile

import numpy as np

import eigenskill as es

scenario = sys.argv[1] if len(sys.argv) > 1 else "grasp"
start_range = float(sys.argv[2]) if len(sys.argv) > 2 else 0.2
rng = np.random.default_rng(int(sys.argv[3]) if len(sys.argv) > 3 else 1)
cell = es.Cell(scenario)  # (1) your robot: connect to the camera and the arm here
spec = cell.spec
folder = tempfile.mkdtemp(prefix="eigenskill_robot_")
frames = 0
send_values = False


def reply(text):
    sys.stdout.write(text + "\n")
    sys.stdout.flush()  # every answer at once: eigenskill waits for it


def write_image(path, img):
    """PGM (gray) or PPM (RGB): what eigenskill reads without any imaging library."""
    with open(path, "wb") as f:
        f.write(b"P%d\n%d %d\n255\n" % (5 if img.ndim == 2 else 6, img.shape[1], img.shape[0]))
        f.write(np.ascontiguousarray(img, dtype=np.uint8).tobytes())


for line in sys.stdin:
    words = line.split()
    if not words:
        continue
    try:
        if words[0] == "hello":  # hello eigenskill-robot 1 outputs=… units=… images=N inputs=…
            fields = dict(w.split("=", 1) for w in words[3:] if "=" in w)
            if fields.get("outputs", "").split(",") != spec["outputs"]:
                reply(f"error this robot moves {','.join(spec['outputs'])}, the model {fields.get('outputs')}")
                continue
            send_values = bool(fields.get("inputs"))
            reply("hello truth" + (" confirm" if scenario == "hole" else ""))
        elif words[0] == "start":  # (2) a real robot: move to a start pose, or wait for the operator
            while True:
                d = rng.uniform(-1, 1, len(spec["range"])) * np.asarray(spec["range"]) * start_range
                if np.any(np.abs(d) > np.asarray(spec["tolerance"])):
                    break
            cell.set_displacement(d)
            if scenario == "hole":
                cell.establish_contact()  # §5.4: contact by force before fine-positioning
            reply("ok")
        elif words[0] == "sense":  # (3) a real robot: grab the camera image (and read the F/T sensor)
            f = cell.sense()
            path = os.path.join(folder, f"frame_{frames % 8}.{'pgm' if f.image.ndim == 2 else 'ppm'}")
            frames += 1
            write_image(path, f.image)
            values = " values " + ",".join(repr(float(v)) for v in f.values) if send_values else ""
            reply(f"frame {path}{values}")
        elif words[0] == "move":  # (4) a real robot: command the relative move and wait until it is done
            cell.move(np.array([float(w) for w in words[1:]]))
            reply("done")
        elif words[0] == "confirm":  # the hole's force check: the head rose into the hole
            reply("yes" if cell.confirm() else "no")
        elif words[0] == "truth":  # only a simulator knows this; a real robot does not advertise it
            reply("truth " + " ".join(repr(float(e)) for e in cell.pose_error()))
        elif words[0] == "quit":
            break
        else:
            reply(f"error unknown request '{words[0]}'")
    except Exception as e:  # the protocol answers every request, even when it fails
        reply(f"error {type(e).__name__}: {e}")
