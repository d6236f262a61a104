#!/usr/bin/python3
"""The second hostile review's faults against the command (issue 31), each a case that failed on the
code before its fix: serve survives non-UTF-8 lines, over-long lines, clients that never read and the
open-file limit, and decodes no image before the count and size are checked; a robot program that
does not read, closes its input or outlives a timeout ends the session and leaves no process behind;
train never opens a FIFO as its output, sim collect never replaces a dataset unasked.
usage: hostile_cli_test.py BUILD_DIR CASE"""
import atexit
import json
import os
import resource
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import zlib

BUILD, CASE = sys.argv[1], sys.argv[2]
E = os.path.join(BUILD, "eigenskill")
T = tempfile.mkdtemp(prefix="eigenskill_hostile_cli_")
atexit.register(shutil.rmtree, T, True)


def run(*args, **kw):
    return subprocess.run([E, "-q", *args], check=True, capture_output=True, text=True, **kw).stdout


def model():
    run("sim", "collect", "--scenario", "grasp", "--grid", "3,3,3", "--out", f"{T}/d")
    run("train", "--data", f"{T}/d", "--components", "3", "--basis", "5,4,4", "--out", f"{T}/m.esk")
    return f"{T}/m.esk", f"{T}/d/image_00013.png"


def big_png(path, w=8192, h=8192):
    """A w×h gray PNG of zeros: a few hundred KB on disk, w·h bytes once decoded."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    z = zlib.compressobj(9)
    row = b"\0" * (w + 1)
    idat = b"".join(z.compress(row) for _ in range(h)) + z.flush()
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) +
                chunk(b"IDAT", idat) + chunk(b"IEND", b""))
    return path


def peak_rss_mb(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return 0


def cpu_seconds(pid):
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def start_server(m, *extra, **kw):
    path = f"{T}/s.sock"
    srv = subprocess.Popen([E, "serve", "--model", m, "--listen", f"unix:{path}", *extra], stderr=subprocess.PIPE,
                           text=True, **kw)
    atexit.register(lambda: srv.poll() is None and srv.kill())
    ready, _, _ = select.select([srv.stderr], [], [], 120)
    assert ready and "listening" in srv.stderr.readline(), srv.poll()
    return srv, path


def connect(path):
    s = socket.socket(socket.AF_UNIX)
    s.connect(path)
    s.settimeout(30)
    return s


def lines(s, n):
    """n answer lines from socket s."""
    buf = b""
    while buf.count(b"\n") < n:
        got = s.recv(65536)
        assert got, "the server closed the connection after %d of %d answers" % (buf.count(b"\n"), n)
        buf += got
    return [json.loads(x) for x in buf.split(b"\n")[:n]]


if CASE == "serve_utf8":
    m, frame = model()
    bad = b"\xff\xfe\xc3(\x80 not utf-8\n"
    p = subprocess.run([E, "serve", "--model", m], input=bad + b'{"id": "\xff"}\n' + frame.encode() + b"\n",
                       capture_output=True, timeout=60)
    assert p.returncode == 0, p.stderr
    answers = [json.loads(x) for x in p.stdout.splitlines()]
    assert len(answers) == 3 and answers[0]["status"] == "error" and answers[1]["status"] == "error", answers
    assert answers[2]["status"] in ("ok", "outside_trained_region"), answers[2]
    srv, path = start_server(m)
    a, b = connect(path), connect(path)
    a.sendall(bad)
    assert lines(a, 1)[0]["status"] == "error"
    b.sendall(frame.encode() + b"\n")
    assert lines(b, 1)[0]["status"] != "error", "the other client lost its server"
    srv.send_signal(signal.SIGTERM)
    assert srv.wait(10) == 0 and not os.path.exists(path)
    # predict --json with a file name that is not UTF-8: every frame is still answered
    odd = os.path.join(T.encode(), b"fr\xffme.png")
    shutil.copy(frame, odd)
    p = subprocess.run([E.encode(), b"predict", b"--model", m.encode(), b"--json", odd, frame.encode()],
                       capture_output=True, timeout=60)
    out = json.loads(p.stdout)
    assert len(out) == 2 and out[0]["status"] == out[1]["status"] != "error", out

elif CASE == "serve_long_line":
    m, frame = model()
    srv, path = start_server(m)
    s = connect(path)
    s.sendall(b"x" * (10 << 20) + b"\n" + frame.encode() + b"\ninfo\n")
    answers = lines(s, 3)
    assert answers[0]["status"] == "error" and "longer than" in answers[0]["error"], answers[0]
    assert answers[1]["status"] != "error" and answers[2]["status"] == "info", answers
    s.settimeout(1)
    try:
        extra = s.recv(65536)
    except socket.timeout:
        extra = b""
    assert extra == b"", f"more answers than requests: {extra[:200]}"
    srv.send_signal(signal.SIGTERM)
    assert srv.wait(10) == 0

elif CASE == "serve_slow_client":
    m, frame = model()
    srv, path = start_server(m, "--client-timeout", "4")
    hog = connect(path)  # asks and asks and never reads an answer
    hog.setblocking(False)
    t0 = time.time()
    while time.time() - t0 < 1.5:
        try:
            hog.send(b"info\n" * 4096)
        except BlockingIOError:
            time.sleep(0.01)
    # meanwhile another client is answered at once, again and again
    other = connect(path)
    for _ in range(20):
        t = time.time()
        other.sendall(frame.encode() + b"\n")
        assert lines(other, 1)[0]["status"] != "error"
        assert time.time() - t < 1, "a client that never reads held the server up"
    time.sleep(5)  # past --client-timeout: the hog is disconnected
    hog.setblocking(True)
    hog.settimeout(5)
    try:
        while hog.recv(1 << 20):
            pass
        gone = True
    except (ConnectionResetError, BrokenPipeError):
        gone = True
    except socket.timeout:
        gone = False
    assert gone, "a client that never read was not disconnected"
    t = time.time()
    srv.send_signal(signal.SIGTERM)
    assert srv.wait(5) == 0 and time.time() - t < 5

elif CASE == "serve_memory":
    m, frame = model()
    big = big_png(f"{T}/big.png")
    srv, path = start_server(m)
    s = connect(path)
    s.sendall((" ".join([big] * 8) + "\n").encode())  # eight images for a model of one
    s.sendall((json.dumps({"images": [big] * 2600}) + "\n").encode())
    s.sendall((big + "\n").encode())  # one image, 8192×8192 for a model of 192×144
    a = lines(s, 3)
    assert a[0]["status"] == "error" and "1 image(s) per frame" in a[0]["error"], a[0]
    assert a[1]["status"] == "error", a[1]
    assert a[2]["status"] == "bad_input" and "8192x8192" in a[2]["reason"] and "192x144" in a[2]["reason"], a[2]
    rss = peak_rss_mb(srv.pid)
    assert rss < 300, f"serve peaked at {rss:.0f} MB"
    srv.send_signal(signal.SIGTERM)
    assert srv.wait(10) == 0
    # a robot whose sense answer names six huge images: refused by count, nothing decoded
    adapter = f"printf 'hello\\nok\\nframe {' '.join([big] * 6)}\\n'; sleep 30"
    args = [E, "servo", "--model", m, "--tolerance", "0.5,0.5,0.5", "--trials", "1", "--robot", adapter, "--robot-timeout", "5"]
    # in an interpreter of its own, so the peak is servo's alone (not this test's collect and train)
    probe = ("import resource, subprocess, sys; p = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
             "print(p.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); print(p.stderr)")
    out = subprocess.run([sys.executable, "-c", probe, *args], capture_output=True, text=True, timeout=60).stdout
    code, rss_kb = map(int, out.split("\n", 1)[0].split())
    assert code == 4 and "sent 6 image(s)" in out, out
    assert rss_kb < 300 * 1024, f"servo --robot peaked at {rss_kb / 1024:.0f} MB"

elif CASE == "serve_emfile":
    m, frame = model()
    srv, path = start_server(m, preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_NOFILE, (24, 24)))
    held = []
    for _ in range(40):  # more clients than the server has descriptors
        try:
            held.append(connect(path))
        except OSError:
            break
    c0 = cpu_seconds(srv.pid)
    time.sleep(2)
    spent = cpu_seconds(srv.pid) - c0
    assert spent < 0.5, f"at the open-file limit the server spun: {spent:.2f} s of CPU in 2 s"
    # the clients it took are answered (descriptors stay free for the image files they name)
    served = 0
    for s in held:
        try:
            s.sendall(frame.encode() + b"\n")
            a = lines(s, 1)[0]
        except (OSError, AssertionError):
            continue  # a refused client: told so and closed
        if "too many clients" in a.get("error", ""):
            continue
        assert a["status"] != "error", a
        served += 1
    assert served >= 1, "no connected client was answered at the open-file limit"
    for s in held:
        s.close()
    time.sleep(0.5)
    s = connect(path)
    s.sendall(frame.encode() + b"\n")
    assert lines(s, 1)[0]["status"] != "error", "no client served after the limit"
    srv.send_signal(signal.SIGTERM)
    assert srv.wait(10) == 0

elif CASE == "robot_no_read":
    m, frame = model()
    # answers everything at once and never reads a request: the pipe to it fills
    adapter = f"exec 3<&0 0</dev/null; printf 'hello\\nok\\n'; while :; do printf 'frame {frame}\\ndone\\n'; done"
    t = time.time()
    p = subprocess.run([E, "servo", "--model", m, "--tolerance", "1e-9,1e-9,1e-9", "--max-steps", "100000",
                        "--trials", "1", "--max-move", "none", "--workspace", "none", "--robot", adapter, "--robot-timeout", "2"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 4 and "did not read" in p.stderr, (p.returncode, p.stderr[-500:])
    assert time.time() - t < 60

elif CASE == "robot_closed_stdin":
    m, frame = model()
    adapter = f"exec 0<&-; printf 'hello\\nok\\n'; while :; do printf 'frame {frame}\\ndone\\n'; sleep 0.01; done"
    p = subprocess.run([E, "servo", "--model", m, "--tolerance", "1e-9,1e-9,1e-9", "--max-steps", "50", "--max-move", "none",
                        "--workspace", "none", "--trials", "1", "--robot", adapter, "--robot-timeout", "5"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 4 and "input is closed" in p.stderr, (p.returncode, p.stderr[-500:])

elif CASE == "robot_orphan":
    m, frame = model()
    for trigger in ("timeout", "sigterm"):
        pidfile = f"{T}/adapter_{trigger}.pid"
        # the shell starts the real program and waits: a SIGTERM to the shell alone leaves it running
        adapter = f"/usr/bin/python3 -c 'import time; time.sleep(300)' & echo $! > {pidfile}; wait"
        args = [E, "servo", "--model", m, "--tolerance", "0.5,0.5,0.5", "--robot", adapter, "--robot-timeout",
                "1" if trigger == "timeout" else "60"]
        p = subprocess.Popen(args, stderr=subprocess.PIPE, text=True)
        if trigger == "sigterm":
            while not os.path.exists(pidfile) or not open(pidfile).read().strip():
                time.sleep(0.05)
            time.sleep(0.3)
            p.send_signal(signal.SIGTERM)
        p.wait(60)
        assert p.returncode != 0, trigger
        pid = int(open(pidfile).read())
        for _ in range(100):
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            os.kill(pid, signal.SIGKILL)
            raise AssertionError(f"the robot program outlived servo ({trigger}): pid {pid}")

elif CASE == "files":
    m, frame = model()
    os.mkfifo(f"{T}/out.esk")
    p = subprocess.run([E, "train", "--data", f"{T}/d", "--components", "3", "--basis", "5,4,4", "--out", f"{T}/out.esk"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "not a regular file" in p.stderr, p.stderr
    labels = open(f"{T}/d/labels.csv").read()
    for target in (f"{T}/d/labels.csv", frame):
        p = subprocess.run([E, "train", "--data", f"{T}/d", "--components", "3", "--out", target], capture_output=True,
                           text=True, timeout=60)
        assert p.returncode == 2 and "not an eigenskill model" in p.stderr, p.stderr
    assert open(f"{T}/d/labels.csv").read() == labels
    p = subprocess.run([E, "sim", "collect", "--scenario", "grasp", "--grid", "2,2,2", "--out", f"{T}/d"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "already holds a dataset" in p.stderr and "--overwrite" in p.stderr, p.stderr
    assert open(f"{T}/d/labels.csv").read() == labels, "an existing dataset was replaced"
    run("sim", "collect", "--scenario", "grasp", "--grid", "2,2,2", "--out", f"{T}/d", "--overwrite")
    assert open(f"{T}/d/labels.csv").read().count("\n") < labels.count("\n")
elif CASE == "servo_limits":
    # a deliberately wrong model (labels negated: every correction points away from the goal)
    run("sim", "collect", "--scenario", "grasp", "--grid", "5,5,5", "--out", f"{T}/d")
    lines = open(f"{T}/d/labels.csv").read().splitlines()
    for i, line in enumerate(lines):
        if not line.startswith(("#", "image,")):
            f = line.split(",")
            f[1:4] = [repr(-float(x)) for x in f[1:4]]
            lines[i] = ",".join(f)
    open(f"{T}/d/labels.csv", "w").write("\n".join(lines) + "\n")
    # (--check none: the check frames beside the grid keep their true labels and would state the error)
    run("train", "--data", f"{T}/d", "--check", "none", "--components", "3", "--basis", "5,5,5", "--out", f"{T}/wrong.esk")
    p = subprocess.run([E, "-q", "servo", "--model", f"{T}/wrong.esk", "--trials", "8", "--trace", f"{T}/tr", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 3, (p.returncode, p.stderr)  # trials that did not converge
    j = json.loads(p.stdout)
    box, step_limit = j["workspace"], j["max_move"]
    assert box == [22.5, 22.5, 30.0] and step_limit == [15.0, 15.0, 20.0], (box, step_limit)  # 1.5× and 1× ±15, ±15, ±20
    stops = [t["stop"] for t in j["trials"]]
    assert "workspace" in stops, stops
    for i in range(8):  # the sum of the moves sent never leaves the box, no move is larger than the limit
        rows = [r.split(",") for r in open(f"{T}/tr/trial_{i:03d}.csv").read().splitlines()]
        head, rows = rows[0], rows[1:]
        cols = [head.index(f"move_{n}") for n in ("dx", "dy", "dth")]
        travelled = [0.0, 0.0, 0.0]
        for r in rows:
            if r[head.index("moved")] == "1":
                for k, c in enumerate(cols):
                    assert abs(float(r[c])) <= step_limit[k] + 1e-9, r
                    travelled[k] += float(r[c])
                    assert abs(travelled[k]) <= box[k] + 1e-9, (i, travelled)
    # --dry-run: one prediction a trial, the move printed, nothing sent
    p = subprocess.run([E, "-q", "servo", "--model", f"{T}/wrong.esk", "--trials", "2", "--dry-run", "--json"],
                       capture_output=True, text=True, timeout=120)
    j = json.loads(p.stdout)
    assert p.returncode == 0 and all(t["steps"] == 0 and t["stop"] == "dry_run" and len(t["would_move"]) == 3
                                     for t in j["trials"]), p.stdout
    p = subprocess.run([E, "-q", "servo", "--model", f"{T}/wrong.esk", "--max-move", "1,2"], capture_output=True, text=True)
    assert p.returncode == 2 and "--max-move needs 3 values" in p.stderr, p.stderr
    # a tolerance the model cannot meet (below its validation RMS): a warning, or with --strict a refusal
    p = subprocess.run([E, "servo", "--model", f"{T}/wrong.esk", "--trials", "1", "--tolerance", "0.01,0.01,0.01", "--strict"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "below the model's expected error" in p.stderr and "--stop-fraction" in p.stderr, p.stderr
    p = subprocess.run([E, "servo", "--model", f"{T}/wrong.esk", "--trials", "1", "--tolerance", "0.01,0.01,0.01"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 3 and p.stderr.count("warning: the tolerance for") == 3, p.stderr
    # evaluate states the model's own figures beside the measured ones: labels of the other sign are a gap
    run("sim", "collect", "--scenario", "grasp", "--samples", "30", "--seed", "5", "--out", f"{T}/held")
    j = json.loads(run("evaluate", "--model", f"{T}/wrong.esk", "--data", f"{T}/held", "--json"))
    assert "stated_false_refusal" in j and all("stated_rms" in o for o in j["outputs"].values()), j
    assert any("above the stated" in g for g in j["gaps"]), j["gaps"]

elif CASE == "robot_session":
    m, frame = model()
    # trial 0 converges (the frame's own correction is tiny against a generous tolerance); the
    # program dies in trial 1: trial 0 is still reported, its trace written, the exit code says so
    adapter = (f"read h; echo hello; read s; echo ok; read q; echo frame {frame}; read s; echo ok; "
               f"read q; exit 1")
    p = subprocess.run([E, "-q", "servo", "--model", m, "--tolerance", "1000,1000,1000", "--trials", "3", "--robot",
                        adapter, "--trace", f"{T}/tr", "--json"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 4, (p.returncode, p.stderr)
    j = json.loads(p.stdout)
    assert len(j["trials"]) == 1 and j["trials"][0]["stop"] == "converged", j
    assert "ended without answering" in j["session_error"], j
    assert os.path.exists(f"{T}/tr/trial_000.csv") and os.path.exists(f"{T}/tr/servo.json")
    # a frame of the wrong size: the trial stops bad_input with both sizes named
    small = f"{T}/small.pgm"
    open(small, "wb").write(b"P5\n40 30\n255\n" + bytes(range(200)) * 6)
    adapter = f"read h; echo hello; read s; echo ok; read q; echo frame {small}; read q"
    p = subprocess.run([E, "-q", "servo", "--model", m, "--tolerance", "0.5,0.5,0.5", "--robot", adapter, "--json"],
                       capture_output=True, text=True, timeout=60)
    j = json.loads(p.stdout)
    assert p.returncode == 3 and j["trials"][0]["stop"] == "bad_input", (p.returncode, j)
    assert "40x30 gray" in j["trials"][0]["reason"] and "192x144 gray" in j["trials"][0]["reason"], j["trials"][0]

else:
    sys.exit(f"unknown case {CASE}")
print(f"ok: hostile {CASE}")
