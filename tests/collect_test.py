#!/usr/bin/python3
"""collect --robot (issue 30): the offline phase through the adapter protocol.
  identity  the dataset collected through examples/05_robot_adapter.py (the simulated cell behind the
            line protocol) equals `sim collect`'s for the same design, bit for bit (grid, Sobol in 4 DOF, hole)
  resume    20 collections interrupted at random (SIGKILL of eigenskill as a power loss, Ctrl-C, an adapter
            that crashes, hangs or answers error) and resumed: no frame lost or repeated, the dataset equal to
            an uninterrupted one bit for bit, no adapter process left, the robot back at the goal after every
            orderly stop
  faults    refusals that name the fix: protocol 1, another design on resume, an existing dataset, a frame
            of another size, a failed move (no return is tried), a cut last line
usage: collect_test.py BUILD_DIR CASE"""
import atexit
import filecmp
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

BUILD, CASE = sys.argv[1], sys.argv[2]
SRC = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
E = os.path.join(BUILD, "eigenskill")
T = tempfile.mkdtemp(prefix="eigenskill_collect_test_")
atexit.register(shutil.rmtree, T, True)
ENV = dict(os.environ, PYTHONPATH=os.path.join(BUILD, "python"))
SIM_ADAPTER = f"/usr/bin/python3 {SRC}/examples/05_robot_adapter.py"

# A robot without a simulator: its image is a smooth pattern shifted by the pose; faults on request.
FAKE = r'''
import os, sys, time
import numpy as np
env = os.environ
log = open(env["FAKE_LOG"], "a") if env.get("FAKE_LOG") else None
def note(s):
    if log: log.write(s + "\n"); log.flush()
note(f"pid {os.getpid()}")
d = None; senses = 0; moves = 0; folder = env.get("FAKE_DIR", "/tmp")
def reply(s):
    sys.stdout.write(s + "\n"); sys.stdout.flush()
def image(p, w=48, h=36):
    x, y = np.meshgrid(np.arange(w), np.arange(h))
    q = np.round(p, 6)
    v = 128 + 90 * np.sin(0.3 * x + 0.05 * q[0]) * np.cos(0.25 * y + 0.04 * q[1]) + 0.5 * q[-1]
    return np.clip(np.round(v), 0, 255).astype(np.uint8)
try:
    for line in sys.stdin:
        w = line.split()
        if not w: continue
        if w[0] == "hello":
            outputs = dict(x.split("=", 1) for x in w[3:] if "=" in x)["outputs"].split(",")
            d = np.zeros(len(outputs))
            reply("hello" if env.get("FAKE_VERSION") == "1" else "hello 2 images=1 inputs=f input_units=N")
        elif w[0] == "goal":
            d[:] = 0; note("goal"); reply("ok")
        elif w[0] == "move":
            moves += 1
            if str(moves) == env.get("FAKE_MOVE_ERROR_AT"): reply("error the arm stopped (protective stop)"); continue
            time.sleep(float(env.get("FAKE_DELAY", "0")))
            d += np.array([float(v) for v in w[1:]]); note("pose " + " ".join(repr(float(v)) for v in d)); reply("done")
        elif w[0] == "sense":
            senses += 1
            if str(senses) == env.get("FAKE_CRASH_AT"): note("crash"); os._exit(1)
            if str(senses) == env.get("FAKE_HANG_AT"): note("hang"); time.sleep(3600)
            if str(senses) == env.get("FAKE_ERROR_AT"): reply("error the camera lost its connection"); continue
            img = image(d, 40 if env.get("FAKE_SIZE_AT") and senses >= int(env["FAKE_SIZE_AT"]) else 48)
            path = os.path.join(folder, f"f{senses % 4}.pgm")
            with open(path, "wb") as f:
                f.write(b"P5\n%d %d\n255\n" % (img.shape[1], img.shape[0]) + img.tobytes())
            reply(f"frame {path} values {float(np.sum(d)):.17g}")
        elif w[0] == "quit":
            break
        else:
            reply("error unknown request")
except BrokenPipeError:
    pass
'''
with open(f"{T}/fake.py", "w") as f:
    f.write(FAKE)


def collect(out, *extra, robot=None, env=None, timeout=120, check=True):
    cmd = [E, "-q", "collect", "--out", out, "--robot", robot or f"/usr/bin/python3 {T}/fake.py", *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env or ENV, timeout=timeout)
    if check and r.returncode != 0:
        sys.exit(f"FAIL: {' '.join(cmd)} exited {r.returncode}: {r.stderr}")
    return r


def same_tree(a, b):
    """Both folders hold the same files with the same bytes (temporaries aside)."""
    fa = sorted(f for f in os.listdir(a) if not f.startswith("."))
    fb = sorted(f for f in os.listdir(b) if not f.startswith("."))
    if fa != fb:
        return f"files differ: {set(fa) ^ set(fb)}"
    for f in fa:  # the check frames' folder too
        if os.path.isdir(os.path.join(a, f)):
            why = same_tree(os.path.join(a, f), os.path.join(b, f))
            if why:
                return f"{f}/: {why}"
    bad = [f for f in fa if not os.path.isdir(os.path.join(a, f)) and
           not filecmp.cmp(os.path.join(a, f), os.path.join(b, f), shallow=False)]
    return f"bytes differ: {bad}" if bad else ""


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not a running adapter
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def check(cond, what):
    if not cond:
        sys.exit("FAIL: " + what)


if CASE == "identity":
    for name, sim_args, robot_args, adapter in [
        ("grid", ["--grid", "3,3,3", "--check-frames", "5"],
         ["--dof", "x,y,theta", "--range", "15,15,20", "--grid", "3,3,3", "--check-frames", "5"], "grasp"),
        ("sobol4", ["--dof", "x,y,z,theta", "--design", "sobol", "--samples", "24", "--seed", "7"],
         ["--dof", "x,y,z,theta", "--range", "15,15,10,20", "--design", "sobol", "--samples", "24", "--seed", "7"], "grasp"),
        ("hole", ["--scenario", "hole", "--grid", "4,4"], ["--dof", "x,y", "--range", "4,4", "--grid", "4,4"], "hole"),
    ]:
        subprocess.run([E, "-q", "sim", "collect", "--out", f"{T}/{name}_sim", *sim_args], check=True, env=ENV)
        collect(f"{T}/{name}_robot", *robot_args, robot=f"{SIM_ADAPTER} {adapter}")
        diff = same_tree(f"{T}/{name}_sim", f"{T}/{name}_robot")
        check(not diff, f"{name}: the adapter's dataset is not sim collect's: {diff}")
        print(f"{name}: identical ({len(os.listdir(f'{T}/{name}_sim'))} files)")
    print("PASS")

elif CASE == "resume":
    # 48 poses of the grid, then 8 check frames: a fault may come in either part
    design = ["--dof", "x,y,theta", "--range", "10,10,15", "--grid", "4,4,3", "--check-frames", "8"]
    ref = f"{T}/ref"
    collect(ref, *design)
    rng = random.Random(30)
    faults = {}
    for rep in range(20):
        out, log = f"{T}/run{rep}", f"{T}/run{rep}.log"
        fault = ["sigkill", "sigint", "crash", "hang", "error"][rep % 5]
        at = rng.randint(2, 57)
        env = dict(ENV, FAKE_LOG=log, FAKE_DIR=T, FAKE_DELAY="0.01")
        extra = []
        if fault == "crash":
            env["FAKE_CRASH_AT"] = str(at)
        elif fault == "hang":
            env["FAKE_HANG_AT"] = str(at)
            extra = ["--robot-timeout", "1"]
        elif fault == "error":
            env["FAKE_ERROR_AT"] = str(at)
        cmd = [E, "-q", "collect", "--out", out, "--robot", f"/usr/bin/python3 {T}/fake.py", *design, *extra]
        p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if fault in ("sigkill", "sigint"):
            time.sleep(rng.uniform(0.25, 0.7))
            p.send_signal(signal.SIGKILL if fault == "sigkill" else signal.SIGINT)
        _, err = p.communicate(timeout=120)
        check(p.returncode != 0, f"rep {rep} ({fault}): an interrupted collection exited 0")
        # resume until done (a resume itself runs without faults)
        env = dict(ENV, FAKE_LOG=log, FAKE_DIR=T)
        for _ in range(3):  # (a signal that came before the first line was written leaves nothing to resume)
            resume = ["--resume"] if os.path.exists(f"{out}/labels.csv") else []
            r = collect(out, *design, *resume, env=env, check=False)
            if r.returncode == 0:
                break
        check(r.returncode == 0, f"rep {rep} ({fault}): the resume failed: {r.stderr}")
        diff = same_tree(ref, out)
        check(not diff, f"rep {rep} ({fault} at {at}): the resumed dataset is not the uninterrupted one: {diff}")
        rows = [l for l in open(f"{out}/labels.csv") if not l.startswith("#")][1:]
        check(len(rows) == 48 and len(set(rows)) == 48, f"rep {rep}: {len(rows)} rows, {len(set(rows))} distinct")
        rows = [l for l in open(f"{out}/check/labels.csv") if not l.startswith("#")][1:]
        check(len(rows) == 8 and len(set(rows)) == 8, f"rep {rep}: {len(rows)} check rows, {len(set(rows))} distinct")
        lines = open(log).read().split("\n")
        pids = [int(l.split()[1]) for l in lines if l.startswith("pid ")]
        deadline = time.time() + 5
        while any(alive(q) for q in pids) and time.time() < deadline:
            time.sleep(0.05)
        check(not any(alive(q) for q in pids), f"rep {rep} ({fault}): an adapter outlived its session: {pids}")
        # an orderly stop (Ctrl-C, an error answer) returns the robot to the goal before it ends
        starts = [i for i, l in enumerate(lines) if l.startswith("pid ")]
        if fault in ("sigint", "error") and len(starts) > 1:  # (a signal before the adapter started moved nothing)
            first = lines[:starts[1]]
            poses = [l for l in first if l.startswith("pose ")]
            # (no move at all: the signal came before the first move, the robot never left the goal)
            check(not poses or all(abs(float(v)) < 1e-9 for v in poses[-1].split()[1:]),
                  f"rep {rep} ({fault}): the robot was not moved back to the goal: {poses[-1:]}")
        faults[fault] = faults.get(fault, 0) + 1
        print(f"rep {rep:2d}: {fault:7s} at ~{at:2d} → resumed, 48 + 8 frames, identical, {len(pids)} adapter(s) gone")
    print(f"PASS: 20 interrupted collections {faults}: 0 frames lost, 0 repeated, 0 adapters left")

elif CASE == "faults":
    design = ["--dof", "x,y", "--range", "5,5", "--grid", "3,3"]
    r = collect(f"{T}/v1", *design, env=dict(ENV, FAKE_VERSION="1"), check=False)
    check(r.returncode == 4 and "speaks protocol 1; collect needs 2" in r.stderr, f"protocol 1: {r.stderr}")
    collect(f"{T}/a", *design)
    r = collect(f"{T}/a", *design, check=False)
    check(r.returncode != 0 and "--resume" in r.stderr and "--overwrite" in r.stderr, f"existing dataset: {r.stderr}")
    r = collect(f"{T}/a", "--dof", "x,y", "--range", "5,5", "--grid", "4,4", "--resume", check=False)
    check(r.returncode != 0 and "not collected with this design" in r.stderr, f"another design: {r.stderr}")
    r = collect(f"{T}/none", *design, "--resume", check=False)
    check(r.returncode != 0 and "nothing to resume" in r.stderr, f"resume of nothing: {r.stderr}")
    # a power loss in the middle of a line: the cut line is dropped, the frame taken again
    text = open(f"{T}/a/labels.csv").read()
    lines = text.split("\n")
    open(f"{T}/a/labels.csv", "w").write("\n".join(lines[:-3]) + "\n" + lines[-3][:9])
    collect(f"{T}/a", *design, "--resume")
    check(open(f"{T}/a/labels.csv").read() == text, "a cut last line was not dropped and taken again")
    # a frame of another size: refused naming both sizes, the robot returned to the goal
    log = f"{T}/size.log"
    r = collect(f"{T}/size", *design, env=dict(ENV, FAKE_SIZE_AT="5", FAKE_LOG=log), check=False)
    check(r.returncode == 4 and "40x36" in r.stderr and "48x36" in r.stderr, f"size change: {r.stderr}")
    check("moved back to the goal" in r.stderr, f"size change: no return to the goal: {r.stderr}")
    last = [l for l in open(log) if l.startswith("pose ")][-1]
    check(all(abs(float(v)) < 1e-9 for v in last.split()[1:]), f"size change: the robot ended at {last}")
    # a move that failed: the pose is unknown, so no return is tried and the message says where it may be
    log = f"{T}/move.log"
    r = collect(f"{T}/move", *design, env=dict(ENV, FAKE_MOVE_ERROR_AT="4", FAKE_LOG=log), check=False)
    check(r.returncode == 4 and "protective stop" in r.stderr and "by hand" in r.stderr, f"failed move: {r.stderr}")
    check(sum(l.startswith("pose ") for l in open(log)) == 3, "after a failed move another move was sent")
    check(len([l for l in open(f"{T}/move/labels.csv") if l.startswith("image_")]) == 3, "frames before the failed move lost")
    print("PASS")
else:
    sys.exit(f"unknown case {CASE}")
