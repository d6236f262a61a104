#!/usr/bin/python3
"""05 — a robot adapter: the program that `eigenskill collect --robot CMD` and `eigenskill servo
--robot CMD` run and talk to over the line protocol of docs/robot-adapter.md (version 2). This one
drives the built-in simulated cell, so the whole path is tested without a robot; for a real robot,
replace the five marked places with your camera and your arm's driver.

usage (as the robot of a collection, then of a servo run):
  eigenskill collect --out data --dof x,y,theta --range 15,15,20 --grid 7,7,7 \\
      --robot 'PYTHONPATH=build/python /usr/bin/python3 examples/05_robot_adapter.py grasp'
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
AXES = {"dx": "x", "dy": "y", "dz": "z", "droll": "roll", "dpitch": "pitch", "dth": "theta"}
cell = None
spec = None
folder = tempfile.mkdtemp(prefix="eigenskill_robot_")
frames = 0
send_values = False


def reply(text):
    try:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()  # every answer at once: eigenskill waits for it
    except BrokenPipeError:  # eigenskill has gone: so does the adapter
        os._exit(0)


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
        if words[0] == "hello":  # hello eigenskill-robot 2 mode=servo|collect outputs=… units=… [images=N inputs=…]
            fields = dict(w.split("=", 1) for w in words[3:] if "=" in w)
            outputs = fields.get("outputs", "").split(",")
            if any(o not in AXES for o in outputs):
                reply(f"error this robot moves along dx,dy,dz,droll,dpitch,dth, not {fields.get('outputs')}")
                continue
            # (1) your robot: connect to the camera and the arm here (the axes are eigenskill's outputs)
            cell = es.Cell(scenario, dof=[AXES[o] for o in outputs] if scenario == "grasp" else [])
            spec = cell.spec
            abilities = "truth" + (" confirm" if scenario == "hole" else "")
            if fields.get("mode") == "collect":  # say what each frame holds: one image and the wrist F/T
                send_values = True
                reply(f"hello 2 images=1 inputs=fx,fy,fz,tx,ty,tz input_units=N,N,N,N·m,N·m,N·m {abilities}")
            else:
                send_values = bool(fields.get("inputs"))
                reply(f"hello 2 {abilities}")
        elif words[0] == "goal":  # (5) a real robot: wait until the operator has put it at the goal pose
            cell.set_displacement(np.zeros(len(spec["outputs"])))
            reply("ok")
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
