#!/usr/bin/python3
"""06 — any camera as the sensor of a skill, and an operator as the arm: a robot adapter for
`eigenskill collect --robot` and `eigenskill servo --robot` (docs/robot-adapter.md, protocol 2)
around OpenCV's VideoCapture (Debian: python3-opencv). The camera is a device (a webcam, /dev/video0)
or a video file; the arm is "manual": every move is printed for the operator, who makes it and
presses Enter. Put your arm's driver where the moves are printed and it is a robot adapter.

usage:
  eigenskill collect --out data --dof x,y --range 10,10 --grid 7,7 \\
      --robot '/usr/bin/python3 examples/06_camera_adapter.py --camera 0'
  eigenskill train --data data --resize 160x120 --out skill.esk     # the webcam's frame as it comes
  eigenskill servo --model skill.esk --tolerance 0.5,0.5 --dry-run \\
      --robot '/usr/bin/python3 examples/06_camera_adapter.py --camera 0'

options:
  --camera N | --video FILE   the frame source (default --camera 0); a video gives one frame per sense
  --no-wait                   print the moves but do not wait for Enter (a video, a test)
  --gray                      send gray frames (default: the camera's colour; the model grays them as trained)
  --folder DIR                where the frame files go (default: a fresh temporary folder)"""
import argparse
import os
import sys
import tempfile

import cv2

args = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
args.add_argument("--camera", type=int, default=0)
args.add_argument("--video")
args.add_argument("--no-wait", action="store_true")
args.add_argument("--gray", action="store_true")
args.add_argument("--folder")
a = args.parse_args()
capture = cv2.VideoCapture(a.video if a.video else a.camera)
folder = a.folder or tempfile.mkdtemp(prefix="eigenskill_camera_")
tty = None
if not a.no_wait:
    try:  # the operator answers on the terminal: stdin and stdout are eigenskill's
        tty = open("/dev/tty", "r+")
    except OSError:
        tty = None
outputs, units, frames = [], [], 0


def reply(text):
    try:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        os._exit(0)


def operator(text):
    """Tell the operator; wait for Enter where there is a terminal to press it on."""
    sys.stderr.write(f"[camera adapter] {text}{' — press Enter when done' if tty else ''}\n")
    sys.stderr.flush()
    if tty:
        tty.readline()


for line in sys.stdin:
    words = line.split()
    if not words:
        continue
    try:
        if words[0] == "hello":  # hello eigenskill-robot 2 mode=… outputs=dx,dy units=mm,mm …
            fields = dict(w.split("=", 1) for w in words[3:] if "=" in w)
            outputs, units = fields.get("outputs", "").split(","), fields.get("units", "").split(",")
            if not capture.isOpened():
                reply(f"error cannot open {'video ' + a.video if a.video else 'camera ' + str(a.camera)}")
                continue
            reply("hello 2 images=1")  # one image per frame, no sensor values
        elif words[0] == "goal":
            operator("put the arm at the goal pose (the pose the skill must reach)")
            reply("ok")
        elif words[0] == "start":
            operator(f"trial {words[1]}: put the arm at a start pose near the goal")
            reply("ok")
        elif words[0] == "move":  # your arm's driver goes here: a relative move in the tool frame
            steps = ", ".join(f"{o[1:]} {float(v):+.3f} {u}" for o, v, u in zip(outputs, words[1:], units))
            operator(f"move the arm by {steps}")
            reply("done")
        elif words[0] == "sense":
            ok, image = capture.read()
            if not ok:
                reply("error the camera gave no frame (a video that has ended, or an unplugged camera)")
                continue
            if a.gray:
                image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
            frames += 1
            path = os.path.join(folder, f"frame_{frames % 4}.png")
            cv2.imwrite(path, image)  # OpenCV's BGR is written as an ordinary RGB PNG
            reply(f"frame {path}")
        elif words[0] == "quit":
            break
        else:
            reply(f"error unknown request '{words[0]}'")
    except Exception as e:  # every request gets an answer, even when it fails
        reply(f"error {type(e).__name__}: {e}")
