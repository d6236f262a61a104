#!/usr/bin/python3
"""eigenskill serve end to end: over stdin and over sockets the answers equal `predict --json` for
the same frames; malformed lines get an error answer and the server goes on; two clients at once
each get their own answers; SIGTERM ends the server and removes its socket; and the process that
serves never loads the simulator (MuJoCo, OSMesa, Mesa's LLVM).
usage: serve_test.py BUILD_DIR CASE   (CASE: stdin | socket | fast_start)"""
import atexit
import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import tempfile
import threading

BUILD, CASE = sys.argv[1], sys.argv[2]
E = os.path.join(BUILD, "eigenskill")
T = tempfile.mkdtemp(prefix="eigenskill_serve_test_")


def run(*args):
    return subprocess.run([E, "-q", *args], check=True, capture_output=True, text=True).stdout


def model():
    run("sim", "collect", "--scenario", "grasp", "--grid", "3,3,3", "--out", f"{T}/d")
    run("train", "--data", f"{T}/d", "--components", "3", "--basis", "5,4,4", "--out", f"{T}/m.esk")
    frames = [f"{T}/d/image_{i:05d}.png" for i in (0, 5, 13, 26)]
    expected = json.loads(run("predict", "--model", f"{T}/m.esk", "--json", *frames))
    for e in expected:
        del e["image"]
    return f"{T}/m.esk", frames, expected


def check_answers(answers, expected, where):
    assert len(answers) == len(expected), (where, answers)
    for a, e in zip(answers, expected):
        assert a == e, (where, a, e)  # the same fields and the same bits as predict --json
        assert list(a["action"]) == ["dx", "dy", "dth"], a  # outputs in the model's order


def no_simulator_in(pid):
    maps = open(f"/proc/{pid}/maps").read()
    for lib in ("mujoco", "OSMesa", "LLVM"):
        assert lib not in maps, f"the serving process loaded {lib}"


if CASE == "stdin":
    m, frames, expected = model()
    bad = ["no_such_image.png", "values 1,2", "", '{"images": [42]}', "x" * 70000]
    lines = [frames[0], bad[0], frames[1], bad[1], bad[2], frames[2], bad[3], frames[3], bad[4],
             '{"id": "frame-7", "images": ["%s"]}' % frames[0], "info"]
    p = subprocess.run([E, "serve", "--model", m], input="\n".join(lines) + "\n", capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    answers = [json.loads(line) for line in p.stdout.splitlines()]
    assert len(answers) == len(lines), (len(answers), len(lines), p.stdout)
    check_answers([answers[i] for i in (0, 2, 5, 7)], expected, "stdin")
    for i in (1, 3, 4, 6, 8):
        assert answers[i]["status"] == "error" and answers[i]["error"], answers[i]
    assert "no_such_image.png" in answers[1]["error"], answers[1]
    assert answers[9]["id"] == "frame-7" and answers[9]["action"] == expected[0]["action"], answers[9]
    assert answers[10]["status"] == "info" and answers[10]["outputs"] == ["dx", "dy", "dth"], answers[10]
    # a helper thread for each projection (--online-threads 2): the same answers, bit for bit
    p2 = subprocess.run([E, "serve", "--model", m, "--online-threads", "2"], input="\n".join(lines) + "\n",
                        capture_output=True, text=True, timeout=60)
    assert p2.returncode == 0 and p2.stdout == p.stdout, p2.stderr
    p3 = subprocess.run([E, "serve", "--model", m, "--online-threads", "3"], input="", capture_output=True, text=True,
                        timeout=60)
    assert p3.returncode != 0 and "online threads" in p3.stderr and "1 (" in p3.stderr, p3.stderr
    # an image sent inline (the file's bytes, base64) is answered as its path is, bit for bit
    import base64
    inline = ['{"id": 1, "images_base64": ["%s"]}' % base64.b64encode(open(f, "rb").read()).decode() for f in frames]
    inline += ['{"images_base64": ["not base64!"]}', '{"images_base64": []}']
    p4 = subprocess.run([E, "serve", "--model", m], input="\n".join(inline) + "\n", capture_output=True, text=True, timeout=60)
    got = [json.loads(x) for x in p4.stdout.splitlines()]
    assert len(got) == len(inline), p4.stdout
    for g in got[:4]:
        assert g.pop("id") == 1
    check_answers(got[:4], expected, "inline")
    assert got[4]["status"] == "error" and "base64" in got[4]["error"], got[4]
    assert got[5]["status"] == "error" and "1 image(s)" in got[5]["error"], got[5]
    # EOF ends the server cleanly, and a last line without a newline is still answered
    p = subprocess.run([E, "serve", "--model", m], input=frames[0], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and json.loads(p.stdout) == expected[0], p.stdout

elif CASE == "socket":
    m, frames, expected = model()

    def client(connect, requests, out):
        s = connect()
        f = s.makefile("rw")
        for r in requests:
            f.write(r + "\n")
            f.flush()
            out.append(json.loads(f.readline()))
        s.close()

    def listening(srv):
        """The server's "listening on" line (it is printed once connections are accepted)."""
        ready, _, _ = select.select([srv.stderr], [], [], 120)
        line = srv.stderr.readline() if ready else ""
        assert "serve: listening on " in line, (line, srv.poll())
        return line

    for spec in ("unix", "tcp"):
        path = f"{T}/serve.sock"
        listen = f"unix:{path}" if spec == "unix" else "tcp:127.0.0.1:0"
        srv = subprocess.Popen([E, "serve", "--model", m, "--listen", listen], stderr=subprocess.PIPE, text=True)
        # a failed check must not leave the server running: ctest would wait for it until its timeout
        atexit.register(lambda p=srv: p.poll() is None and p.kill())
        line = listening(srv)
        if spec == "unix":
            assert line.strip() == f"serve: listening on unix:{path}", line

            def connect():
                s = socket.socket(socket.AF_UNIX)
                s.connect(path)
                return s
        else:
            port = int(re.search(r"tcp:127\.0\.0\.1:(\d+)", line).group(1))

            def connect():
                return socket.create_connection(("127.0.0.1", port))
        # two clients at once, interleaving their requests; each gets its own answers in order
        a, b = [], []
        ta = threading.Thread(target=client, args=(connect, frames * 5, a))
        tb = threading.Thread(target=client, args=(connect, list(reversed(frames)) * 5 + ["bad.png"], b))
        ta.start()
        tb.start()
        ta.join(60)
        tb.join(60)
        check_answers(a, expected * 5, spec + " client A")
        check_answers(b[:-1], list(reversed(expected)) * 5, spec + " client B")
        assert b[-1]["status"] == "error", b[-1]
        c = []  # one after another: a third client still served
        client(connect, frames[:1], c)
        check_answers(c, expected[:1], spec + " client C")
        no_simulator_in(srv.pid)
        srv.send_signal(signal.SIGTERM)
        assert srv.wait(30) == 0, "SIGTERM must end the server cleanly"
        if spec == "unix":
            assert not os.path.exists(path), "the socket file was left behind"
    # only loopback is served
    p = subprocess.run([E, "serve", "--model", m, "--listen", "tcp:0.0.0.0:0"], capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "loopback" in p.stderr, p.stderr

elif CASE == "fast_start":
    # Commands that do not simulate never load MuJoCo, OSMesa or Mesa's LLVM: not in the link line,
    # and not in the memory of a running predictor.
    ldd = subprocess.run(["ldd", E], capture_output=True, text=True).stdout
    for lib in ("mujoco", "OSMesa", "LLVM"):
        assert lib not in ldd, f"eigenskill links {lib}:\n{ldd}"
    m, frames, expected = model()
    srv = subprocess.Popen([E, "serve", "--model", m], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    srv.stdin.write(frames[0] + "\n")
    srv.stdin.flush()
    assert json.loads(srv.stdout.readline()) == expected[0]
    no_simulator_in(srv.pid)
    srv.stdin.close()
    assert srv.wait(30) == 0
else:
    sys.exit(f"unknown case {CASE}")
print(f"ok: serve {CASE}")
