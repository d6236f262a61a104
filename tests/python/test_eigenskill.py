"""The Python module against independent truth: the command line (predict --json), the same data
on disk, the library's own messages, and the simulated cell's true pose error.
Run by ctest as /usr/bin/python3 -m pytest with PYTHONPATH=build/python and EIGENSKILL_BUILD=build."""
import json
import math
import os
import re
import subprocess

import numpy as np
import pytest

import eigenskill as es

needs_sim = pytest.mark.skipif(not es.has_sim, reason="built with -DEIGENSKILL_SIM=OFF: no simulated cell")

BUILD = os.environ["EIGENSKILL_BUILD"]
E = os.path.join(BUILD, "eigenskill")
STUB = os.path.join(os.path.dirname(es.__file__), "__init__.pyi")


def blob(x, y, th, w=48, h=36):
    """A textured blob shifted by (x, y) pixels and turned by th: a synthetic camera frame."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    u0, v0 = xx - w / 2 - x, yy - h / 2 - y
    u, v = math.cos(th) * u0 + math.sin(th) * v0, -math.sin(th) * u0 + math.cos(th) * v0
    val = 90 + 120 * np.exp(-0.5 * (u**2 / (w / 5) ** 2 + v**2 / (h / 9) ** 2)) + 6 * np.sin(0.3 * xx) * np.cos(0.25 * yy)
    return np.clip(np.round(val), 1, 255).astype(np.uint8)


def write_pgm(path, img):
    with open(path, "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (img.shape[1], img.shape[0]))
        f.write(img.tobytes())


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("data")
    rng = np.random.default_rng(1)
    moves = rng.uniform(-1, 1, size=(150, 2))
    images = np.stack([blob(4 * x, 4 * y, 0.0) for x, y in moves])
    with open(d / "labels.csv", "w") as f:
        f.write("# outputs: dx,dy\nimage,dx,dy\n")
        for i, (img, (x, y)) in enumerate(zip(images, moves)):
            write_pgm(d / f"f{i:03d}.pgm", img)
            f.write(f"f{i:03d}.pgm,{-x!r},{-y!r}\n")
    return d, images, -moves


def test_fit_from_arrays_equals_fit_from_the_same_data_on_disk(data, tmp_path):
    folder, images, labels = data
    a = es.SkillModel.fit(str(folder), components=4, basis=[7, 7, 5, 5])
    b = es.SkillModel.fit(images=images, outputs=labels, output_names=["dx", "dy"], components=4, basis=[7, 7, 5, 5])
    a.save(str(tmp_path / "a.esk"))
    b.save(str(tmp_path / "b.esk"))
    assert (tmp_path / "a.esk").read_bytes() == (tmp_path / "b.esk").read_bytes()
    # the same from a dict of outputs, and from float images of the same values
    c = es.SkillModel.fit(images=images.astype(np.float32), outputs={"dx": labels[:, 0], "dy": labels[:, 1]},
                          components=4, basis=[7, 7, 5, 5])
    c.save(str(tmp_path / "c.esk"))
    assert (tmp_path / "c.esk").read_bytes() == (tmp_path / "a.esk").read_bytes()


def test_a_check_folder_beside_the_data_states_the_figures_as_train_does(data, tmp_path):
    folder, images, labels = data
    import shutil
    d = tmp_path / "d"
    shutil.copytree(folder, d)
    (d / "check").mkdir()
    rng = np.random.default_rng(7)
    with open(d / "check" / "labels.csv", "w") as f:  # frames at other poses, never trained on
        f.write("# outputs: dx,dy\nimage,dx,dy\n")
        for i, (x, y) in enumerate(rng.uniform(-0.9, 0.9, size=(20, 2))):
            write_pgm(d / "check" / f"c{i:03d}.pgm", blob(4 * x, 4 * y, 0.0))
            f.write(f"c{i:03d}.pgm,{-x!r},{-y!r}\n")
    m = es.SkillModel.fit(str(d), components=4, basis=[7, 7, 5, 5])
    assert m.fit_summary["validation_frames"] == 20 and m.fit_summary["validation_folds"] == 0
    folds = es.SkillModel.fit(str(d), components=4, basis=[7, 7, 5, 5], check=False)
    assert folds.fit_summary["validation_frames"] == 0 and folds.fit_summary["validation_folds"] == 5
    m.save(str(tmp_path / "py.esk"))
    subprocess.run([E, "-q", "train", "--data", str(d), "--components", "4", "--basis", "7,7,5,5", "--out",
                    str(tmp_path / "cli.esk")], check=True, capture_output=True)
    assert (tmp_path / "py.esk").read_bytes() == (tmp_path / "cli.esk").read_bytes()  # one default, two entry points


def test_predict_equals_the_command_line_bit_for_bit(data, tmp_path):
    folder, images, labels = data
    m = es.SkillModel.fit(str(folder), components=4, basis=[7, 7, 5, 5])
    m.save(str(tmp_path / "m.esk"))
    frames = [str(folder / f"f{i:03d}.pgm") for i in (0, 7, 42, 149)]
    cli = json.loads(subprocess.run([E, "predict", "--model", str(tmp_path / "m.esk"), "--json", *frames],
                                    check=True, capture_output=True, text=True).stdout)
    for i, want in zip((0, 7, 42, 149), cli):
        p = m.predict(images[i])
        assert p.status == want["status"]
        assert p.action_dict == want["action"]  # exact: JSON carries every bit of a double
        assert list(p.components) == want["components"]
        assert p.residual == want["residual"] and p.distance == want["distance"]
    # a non-contiguous view is read in place and gives the same answer
    wide = np.zeros((36, 96), np.uint8)
    wide[:, ::2] = images[7]
    assert m.predict(wide[:, ::2]).action_dict == cli[1]["action"]
    # the batch call agrees with frame-by-frame
    batch = m.predict_batch(images[[0, 7, 42, 149]])
    assert batch["status"] == [c["status"] for c in cli]
    assert np.array_equal(batch["action"], np.array([[c["action"]["dx"], c["action"]["dy"]] for c in cli]))


def test_every_front_end_reports_the_fit_and_the_novelty_with_the_same_keys(data, tmp_path):
    """One renderer per result (docs/json.md): train --json, inspect --json, the report's data and the
    Python module carry the fit summary and the novelty calibration with one key set and equal values."""
    folder, _, _ = data
    model = str(tmp_path / "m.esk")
    run = lambda *a: subprocess.run([E, "-q", *a], check=True, capture_output=True, text=True).stdout  # noqa: E731
    train = json.loads(run("train", "--data", str(folder), "--components", "4", "--basis", "7,7,5,5", "--out", model, "--json"))
    inspect = json.loads(run("inspect", "--model", model, "--json"))
    run("report", "--model", model, "--out", str(tmp_path / "r"))
    report = json.load(open(tmp_path / "r" / "data" / "manifest.json"))["models"][0]
    m = es.SkillModel.load(model)
    fit_keys = set(train["fit"])
    assert {"termination", "message", "training_rms", "validation_rms", "validation_source"} <= fit_keys, fit_keys
    assert set(inspect["fit"]) == fit_keys and set(report["fit"]) == fit_keys and set(m.fit_summary) == fit_keys
    nv_keys = set(train["novelty"])
    assert nv_keys == {"components", "folds", "check_frames", "residual_threshold", "distance_threshold", "false_refusal"}
    assert set(inspect["novelty"]) == nv_keys | {"unfamiliar_factor"} and set(report["novelty"]) == nv_keys
    assert set(m.novelty) == nv_keys | {"held_out"}
    for k in nv_keys:  # the same calibration, whoever reports it
        assert train["novelty"][k] == inspect["novelty"][k] == report["novelty"][k] == m.novelty[k], k
    for k in ("training_rms", "validation_rms"):
        assert train["fit"][k] == report["fit"][k] == list(m.fit_summary[k]), k
    assert train["components"] == inspect["components"] == report["components"] == m.components == 4


def test_two_online_threads_predict_the_bits_of_one(data):
    _, images, labels = data
    big = np.stack([np.kron(img, np.ones((4, 4), np.uint8)) for img in images])  # 192×144: the projection is shared
    m = es.SkillModel.fit(images=big, outputs=labels, output_names=["dx", "dy"], components=4, basis=[7, 7, 5, 5])
    assert es.online_threads() == 1
    want = [m.predict(img) for img in big[:20]]
    try:
        es.set_online_threads(2)
        assert es.online_threads() == 2
        for img, w in zip(big[:20], want):
            p = m.predict(img)
            assert p.action_dict == w.action_dict and list(p.components) == list(w.components)
            assert p.residual == w.residual and p.distance == w.distance
        es.set_online_threads(2, spin_us=0)  # the helper asleep between calls
        assert m.predict(big[3]).action_dict == want[3].action_dict
    finally:
        es.set_online_threads(1)
    for bad in (0, 3):
        with pytest.raises(es.OptionError, match="online threads"):
            es.set_online_threads(bad)
    for bad in (-1.0, float("nan"), 1e30):
        with pytest.raises(es.OptionError, match="spin_us"):
            es.set_online_threads(2, spin_us=bad)
    assert es.online_threads() == 1


def test_wrong_shapes_and_dtypes_get_clear_errors(data):
    folder, images, labels = data
    m = es.SkillModel.fit(str(folder), components=3, basis=[7, 7, 5])
    with pytest.raises(es.OptionError, match="4 channels"):
        m.predict(np.zeros((36, 48, 4), np.uint8))
    with pytest.raises(es.OptionError, match="shape"):
        m.predict(np.zeros((2, 36, 48, 3, 1), np.uint8))
    with pytest.raises(es.OptionError, match="dtype"):
        m.predict(np.array([["a"]]))
    p = m.predict(np.zeros((30, 48), np.uint8))  # the wrong size is a status, not an exception (the online call)
    assert p.status == "bad_input" and "size" in p.reason
    with pytest.raises(es.OptionError, match="components"):
        es.SkillModel.fit(images=images, outputs=labels, components=99)
    with pytest.raises(es.OptionError, match="rate_decay"):
        es.SkillModel.fit(images=images, outputs=labels, rate_decay="fast")
    with pytest.raises(es.OptionError, match="one image per row"):
        es.SkillModel.fit(images=images[:10], outputs=labels)
    with pytest.raises(es.ModelFileError, match="no-such.esk"):
        es.SkillModel.load("no-such.esk")
    assert issubclass(es.OptionError, es.Error) and issubclass(es.Error, RuntimeError)


def test_eigenspace_and_controller_are_readable(data):
    folder, images, labels = data
    m = es.SkillModel.fit(str(folder), components=4, basis=[7, 7, 5, 5])
    e = m.eigenspace
    A = e.eigenvectors
    N = m.novelty["components"]  # the controller uses the first 4, the novelty tests all N
    assert m.components == 4 and N >= 4
    assert A.shape == (48 * 36, N) and np.allclose(A.T @ A, np.eye(N), atol=1e-5)
    assert np.all(np.diff(e.eigenvalues) <= 0) and len(e.spectrum) >= 4
    p = np.zeros(N, np.float32)
    p[:4] = [1.0, -2.0, 0.5, 0.0]
    x = A @ p + e.mean  # a point of the eigenspace
    assert np.allclose(e.project(x), p, atol=1e-3) and e.residual(x) < 1e-3
    c = m.controller
    assert c.grid == [7, 7, 5, 5] and c.control_vertices.shape == (7 * 7 * 5 * 5, 2) and c.rules == 1225
    assert "IF p1 IS X1_0" in c.rules_text(["p1", "p2", "p3", "p4"], m.outputs, 3)
    assert m.fit_summary["validation_rms"].shape == (2,)


def test_the_stub_lists_every_option_with_the_commands_default():
    text = open(STUB).read()
    fit = text[text.index("def fit("):text.index(') -> "SkillModel"', text.index("def fit("))]
    stub = dict(re.findall(r"^\s+(\w+): [^=\n]+= ([^,\n]+),", fit, re.M))
    for o in es.option_table():
        if o["name"] in ("inputs", "outputs"):  # fit's data arguments name them for folders
            continue
        assert o["name"] in stub, f"{o['name']} missing from the stub"
        want = {"": {"()", '""'}, "true": {"True"}, "false": {"False"}}.get(o["default"], {o["default"], f'"{o["default"]}"'})
        assert stub[o["name"]] in want, (o["name"], stub[o["name"]], o["default"])


@needs_sim
def test_a_python_robot_loop_around_the_simulated_cell_converges(tmp_path):
    cell = es.Cell("grasp")
    cell.collect(str(tmp_path / "d"), grid=[5, 5, 5], range_scale=0.3)  # ±4.5 mm, ±6°
    m = es.SkillModel.fit(str(tmp_path / "d"), components=5, basis=[9, 7, 7, 5, 5])
    tol = np.array(cell.spec["tolerance"])
    rng = np.random.default_rng(3)
    ok = 0
    for trial in range(6):
        cell.set_displacement(rng.uniform(-1, 1, 3) * np.array([3.0, 3.0, 4.0]))
        for step in range(20):  # the loop a user writes: sense, predict, stop or move
            p = m.predict(cell.sense().image)
            assert p.status in ("ok", "outside_trained_region"), p
            if np.all(np.abs(p.action) <= tol):
                break
            cell.move(p.action)
        ok += bool(np.all(np.abs(cell.pose_error()) <= tol))  # scored by the simulator's truth
    assert ok >= 5
    # the library's loop around the same cell, and around a robot written in Python
    cell.set_displacement(np.array([2.0, -2.0, 3.0]))
    r = es.run_servo(m, cell)
    assert r["converged"] and np.all(np.abs(r["true_error"]) <= tol), r

    class Robot:  # any object with sense() and move(): here the simulated cell behind a Python facade
        def __init__(self):
            self.moves = 0

        def sense(self):
            return cell.sense()

        def move(self, correction):
            self.moves += 1
            cell.move(correction)

        def pose_error(self):
            return cell.pose_error()

    robot = Robot()
    cell.set_displacement(np.array([-2.5, 1.5, -3.0]))
    r = es.run_servo(m, robot, tolerance=tol)
    assert r["converged"] and robot.moves == r["steps"] and r["true_error"] is not None


@needs_sim
def test_the_cell_takes_more_axes_and_ranges():
    cell = es.Cell("grasp", dof=["x", "y", "z", "theta"], range=[10, 10, 10, 15])
    assert cell.spec["outputs"] == ["dx", "dy", "dz", "dth"] and cell.spec["units"] == ["mm", "mm", "mm", "deg"]
    assert list(cell.spec["range"]) == [10, 10, 10, 15]
    near = cell.sense().image
    cell.set_displacement(np.array([0.0, 0.0, 8.0, 0.0]))  # the hand 8 mm higher: the view changes
    assert not np.array_equal(cell.sense().image, near)
    with pytest.raises(es.OptionError, match="not an axis"):
        es.Cell("grasp", dof=["x", "q"])
    with pytest.raises(es.OptionError, match="one per axis"):
        es.Cell("grasp", dof=["x", "y"], range=[1])


class PatternRobot:
    """A robot in Python: its camera sees a pattern shifted by its pose; it logs its moves."""

    def __init__(self):
        self.at = np.zeros(2)
        self.moves = []

    def sense(self):
        x, y = np.meshgrid(np.arange(32), np.arange(24))
        img = 128 + 80 * np.sin(0.4 * x + 0.3 * self.at[0]) * np.cos(0.3 * y + 0.2 * self.at[1])
        return {"images": [np.round(img).astype(np.uint8)]}["images"]

    def move(self, c):
        self.moves.append(np.array(c))
        self.at = self.at + c


def test_collect_drives_a_python_robot_and_labels_are_the_moves_back(tmp_path):
    robot = PatternRobot()
    r = es.collect(robot, str(tmp_path / "d"), dof=["x", "y"], range=[4, 2], design="sobol", samples=16, seed=3)
    assert r["frames"] == 16 and r["taken"] == 16 and r["goal_change"] == 0
    assert np.allclose(robot.at, 0)  # back at the goal
    labels = [l for l in open(tmp_path / "d" / "labels.csv") if l.startswith("image_")]
    poses = np.cumsum(robot.moves[:-1], axis=0)  # where the robot was at each frame
    got = np.array([[float(v) for v in l.split(",")[1:3]] for l in labels])
    assert np.allclose(got, -poses, atol=1e-12)
    assert np.all(np.abs(poses) <= [4, 2])
    again = es.collect(PatternRobot(), str(tmp_path / "d"), dof=["x", "y"], range=[4, 2], design="sobol", samples=16,
                       seed=3, resume=True)
    assert again["resumed_from"] == 16 and again["taken"] == 0
    with pytest.raises(Exception, match="--resume"):
        es.collect(PatternRobot(), str(tmp_path / "d"), dof=["x", "y"], range=[4, 2], samples=16)


FAKE_ROBOT = r'''
import os, sys
import numpy as np
d = None; n = 0; folder = sys.argv[1]
def reply(s):
    sys.stdout.write(s + "\n"); sys.stdout.flush()
for line in sys.stdin:
    w = line.split()
    if not w: continue
    if w[0] == "hello":
        d = np.zeros(len(dict(x.split("=", 1) for x in w[3:] if "=" in x)["outputs"].split(",")))
        reply("hello 2 images=1 truth")
    elif w[0] in ("goal", "start"):
        d[:] = 0 if w[0] == "goal" else [1.5, -1.0]; reply("ok")
    elif w[0] == "move":
        d += np.array([float(v) for v in w[1:]]); reply("done")
    elif w[0] == "truth":
        reply("truth " + " ".join(repr(float(v)) for v in d))
    elif w[0] == "sense":
        n += 1
        x, y = np.meshgrid(np.arange(32), np.arange(24))
        img = np.round(128 + 80 * np.sin(0.4 * x + 0.3 * d[0]) * np.cos(0.3 * y + 0.2 * d[1])).astype(np.uint8)
        path = os.path.join(folder, f"f{n % 3}.pgm")
        open(path, "wb").write(b"P5\n32 24\n255\n" + img.tobytes())
        reply("frame " + path)
    elif w[0] == "quit":
        break
'''


def test_a_robot_program_collects_and_servos_from_python(tmp_path):
    script = tmp_path / "robot.py"
    script.write_text(FAKE_ROBOT)
    cmd = f"/usr/bin/python3 {script} {tmp_path}"
    robot = es.RobotProgram(cmd, dof=["x", "y"])
    assert robot.version == 2 and robot.images == 1 and robot.inputs == []
    r = es.collect(robot, str(tmp_path / "d"), dof=["x", "y"], range=[4, 3], grid=[7, 7])
    robot.close()
    assert r["frames"] == 49 and r["goal_change"] == 0
    model = es.SkillModel.fit(str(tmp_path / "d"), components=3, basis=[7, 7, 5], controller="knn")
    program = es.RobotProgram(cmd, model=model)
    assert program.knows_truth
    program.start(0)  # the fake robot starts 1.5, -1.0 away
    out = es.run_servo(model, program, tolerance=[0.5, 0.5], max_steps=8)
    assert out["converged"] and np.all(np.abs(out["true_error"]) <= 0.5), out
    with pytest.raises(Exception, match="never started"):
        es.RobotProgram.__new__(es.RobotProgram).sense()
