"""The second hostile review's faults against the Python module (issue 31): arrays whose shapes
overflow an int, zero-stride views of astronomic size, models made without fit or load, NUL bytes
in names, and a Python robot's NaN frame. Each case runs in a child interpreter, so a crash is a
failed test rather than a dead test run."""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import eigenskill as es


def child(code, timeout=60):
    """Runs code in a fresh interpreter with a small image model `m` (48×36 gray, 3 outputs)."""
    prelude = textwrap.dedent("""
        import numpy as np, eigenskill as es
        from numpy.lib.stride_tricks import as_strided
        rng = np.random.default_rng(0)
        yy, xx = np.mgrid[0:36, 0:48]
        def frame(x, y):
            return np.clip(90 + 120 * np.exp(-((xx - 24 - x) ** 2 + (yy - 18 - y) ** 2) / 60.0) + 6 * np.sin(0.3 * xx), 1, 255).astype(np.uint8)
        moves = rng.uniform(-4, 4, size=(80, 2))
        m = es.SkillModel.fit(images=np.stack([frame(x, y) for x, y in moves]), outputs=-moves, components=3, basis=[5, 5, 4])
        def refused(f, *words):
            try:
                f()
            except es.Error as e:
                assert all(w in str(e) for w in words), (str(e), words)
                return
            raise AssertionError("accepted: " + repr(f))
    """)
    p = subprocess.run([sys.executable, "-c", prelude + textwrap.dedent(code) + "\nprint('survived')"],
                       capture_output=True, text=True, timeout=timeout, env=os.environ)
    assert p.returncode == 0 and "survived" in p.stdout, (p.returncode, p.stderr[-2000:])


def test_shapes_beyond_an_int_are_refused_not_wrapped():
    child("""
        z = np.zeros(1, np.uint8)
        refused(lambda: m.predict(as_strided(z, shape=(36, 48, 2**32 + 3), strides=(0, 0, 0))), "channels")
        refused(lambda: m.predict(as_strided(z, shape=(36, 2**32 + 48), strides=(0, 0))), "rows and columns")
        refused(lambda: m.predict(as_strided(z, shape=(2**31, 48), strides=(0, 0))), "rows and columns")
        refused(lambda: m.predict_batch(as_strided(z, shape=(2**32 + 1, 36, 48), strides=(0, 0, 0))), "split the batch")
        refused(lambda: m.predict_batch(as_strided(z, shape=(5, 36, 48, 2**32 + 1), strides=(0, 0, 0, 0))), "channels")
        # a broadcast view of a sane size is read in place, as any strided array
        p = m.predict(as_strided(np.full(1, 100, np.uint8), shape=(36, 48), strides=(0, 0)))
        assert p.status in ("ok", "outside_trained_region", "unfamiliar_pattern"), p
        b = m.predict_batch(np.stack([frame(0, 0)] * 3))
        assert list(b["status"]) == [m.predict(frame(0, 0)).status] * 3
    """)


def test_a_model_is_made_only_by_fit_or_load():
    child("""
        for make in (lambda: es.SkillModel.__new__(es.SkillModel), lambda: es.SkillModel()):
            try:
                e = make()
            except TypeError as x:
                assert "SkillModel.load" in str(x) or "constructor" in str(x), x
            else:
                raise AssertionError("made a SkillModel without a model behind it")
        assert es.SkillModel.load.__doc__ and m.outputs == ["y1", "y2"]  # the models load and fit make still work
        for cls in (es.Prediction, es.Eigenspace, es.BsplineController, es.Frame):
            try:
                cls.__new__(cls)
            except TypeError:
                pass
            else:
                raise AssertionError(f"{cls.__name__}.__new__ made an empty object")
        if es.has_sim:
            c = es.Cell.__new__(es.Cell)  # never initialised: every use refuses
            for use in (c.sense, lambda: c.move(np.zeros(3)), c.pose_error, lambda: c.spec, lambda: es.run_servo(m, c)):
                refused(use, "never made")
        assert m.eigenspace.components >= 3 and m.controller.rules > 0 and m.predict(frame(0, 0)).status
    """)


def test_nul_bytes_in_names_are_refused(tmp_path):
    child(f"""
        m.save({str(tmp_path / "m.esk")!r})
        refused(lambda: es.SkillModel.load({str(tmp_path / "m.esk")!r} + "\\0junk"), "NUL")
        refused(lambda: m.save({str(tmp_path / "n.esk")!r} + "\\0junk"), "NUL")
    """)
    assert not (tmp_path / "n.esk").exists()


def test_save_never_replaces_a_file_that_is_not_a_model(tmp_path):
    labels = tmp_path / "labels.csv"
    labels.write_text("image,dx\n")
    child(f"""
        refused(lambda: m.save({str(labels)!r}), "not an eigenskill model")
        for name in ("a,b.esk", "new\\nline.esk"):  # any name the file system takes, and it loads back
            path = {str(tmp_path)!r} + "/" + name
            m.save(path)
            assert es.SkillModel.load(path).outputs == m.outputs
    """)
    assert labels.read_text() == "image,dx\n"
    # output names and units go into comma lists: one that would read back as two is refused at fit
    child("""
        imgs = np.stack([frame(x, y) for x, y in moves])
        for names, units in ((["a,b", "c"], None), (["a\\nb", "c"], None), (["-", "c"], None), (["a", "c"], ["mm", "m,m"])):
            refused(lambda: es.SkillModel.fit(images=imgs, outputs=-moves, output_names=names, units=units, components=3),
                    "not a usable name")
    """)


def test_a_python_robots_nan_frame_stops_the_loop_without_a_move():
    child("""
        class Robot:
            moves = 0
            def sense(self):
                f = frame(1, 1).astype(np.float32)
                f[3, 4] = np.nan
                return f
            def move(self, c):
                Robot.moves += 1
        assert m.predict(Robot().sense()).status == "bad_input"
        r = es.run_servo(m, Robot(), tolerance=np.full(2, 0.1))
        assert r["reason"] == "bad_input" and r["steps"] == 0 and Robot.moves == 0, r
        # a float frame is rounded as the library rounds everywhere (a dataset in memory): 99.6 → 100
        class Float(Robot):
            def sense(self):
                return np.full((36, 48), 99.6, np.float32)
        r = es.run_servo(m, Float(), tolerance=np.full(2, 1e9), keep_frames=True)
        assert int(r["trace"][0]["image"][0, 0]) == 100, r["trace"][0]["image"][0, 0]
    """)
