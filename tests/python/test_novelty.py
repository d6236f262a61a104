"""Novelty detection on real images (docs/novelty.md): a skill trained on shifted crops of a
photograph (matplotlib's grace_hopper.jpg, from Debian's python-matplotlib-data) must accept
genuine held-out crops — also with sensor noise and a brightness change — and refuse frames no
training frame resembles: an unrelated scene, the camera covered, overexposed, uniform gray, the
photograph mirrored, its negative, noise. Thresholds are the model's own (calibrated on held-out
training frames by cross-validation); nothing here is tuned to these classes."""
import os

import matplotlib.image as mpimg
import numpy as np
import pytest

import eigenskill as es

SAMPLES = "/usr/share/matplotlib/mpl-data/sample_data"
W, H, SHIFT = 96, 72, 12  # crops of W×H, shifted by up to ±SHIFT pixels in x and y


def gray(path):
    img = mpimg.imread(path)
    if img.dtype != np.uint8:
        img = np.round(np.clip(img, 0, 1) * 255).astype(np.uint8)
    if img.ndim == 3:
        img = np.round(img[..., :3] @ np.array([0.299, 0.587, 0.114])).astype(np.uint8)
    return img


@pytest.fixture(scope="module")
def photo():
    path = os.path.join(SAMPLES, "grace_hopper.jpg")
    if not os.path.exists(path):
        pytest.skip("python-matplotlib-data is not installed")
    img = gray(path)
    cy, cx = img.shape[0] // 2 - 60, img.shape[1] // 2 - 50  # the face
    def crop(dx, dy, src=img, y0=cy, x0=cx):
        y, x = int(round(y0 + dy)), int(round(x0 + dx))
        return np.ascontiguousarray(src[y - H // 2:y + H // 2, x - W // 2:x + W // 2])
    return img, crop


def test_photo_crops_accepted_and_unfamiliar_frames_refused(photo):
    img, crop = photo
    grid = np.linspace(-SHIFT, SHIFT, 13)
    moves = np.array([(x, y) for y in grid for x in grid])  # 169 training crops
    images = np.stack([crop(x, y) for x, y in moves])
    m = es.SkillModel.fit(images=images, outputs=-moves, output_names=["dx", "dy"], components=4, basis=[7, 7, 5, 5])
    assert m.novelty["folds"] == 5 and 0 <= m.novelty["false_refusal"] <= 0.03

    rng = np.random.default_rng(7)
    shifts = rng.uniform(-SHIFT, SHIFT, size=(200, 2))
    genuine = np.stack([crop(x, y) for x, y in shifts])
    noisy = np.clip(genuine + rng.normal(0, 2, genuine.shape), 0, 255).astype(np.uint8)
    brighter = np.clip(genuine * 1.1, 0, 255).astype(np.uint8)  # a light 10% brighter
    g = genuine[:100].astype(np.float64)
    other = gray(os.path.join(SAMPLES, "Minduka_Present_Blue_Pack.png"))
    unrelated = np.stack([np.ascontiguousarray(other[y:y + H, x:x + W])
                          for x, y in zip(rng.integers(0, other.shape[1] - W, 100), rng.integers(0, other.shape[0] - H, 100))])
    far = np.stack([crop(x, y) for x, y in rng.uniform(60, 90, size=(100, 2)) * rng.choice([-1, 1], size=(100, 2))])
    u8 = lambda a: np.ascontiguousarray(np.clip(np.round(a), 0, 255).astype(np.uint8))
    unfamiliar = {
        "unrelated scene": unrelated,
        "another part of the photograph": far,
        "dark": u8(rng.normal(4, 2, g.shape)),
        "overexposed": u8(3 * g + 80),
        "uniform gray": u8(np.full(g.shape, 128.0)),
        "flipped": u8(g[:, :, ::-1]),
        "inverted": u8(255 - g),
        "noise": u8(rng.uniform(0, 255, g.shape)),
    }

    def refused(frames):
        return np.mean(np.array(m.predict_batch(frames)["status"]) == "unfamiliar_pattern")

    for name, frames in {"genuine": genuine, "genuine + noise": noisy, "genuine, 10% brighter": brighter}.items():
        assert refused(frames) <= 0.02, name
    for name, frames in unfamiliar.items():
        assert refused(frames) >= 0.99, name

    # the refusal names its test and never comes with a move the caller could mistake for ok
    p = m.predict(unfamiliar["uniform gray"][0])
    assert p.status == "unfamiliar_pattern" and p.refused_by in ("residual", "distance") and not p.ok
    assert p.residual > m.novelty["residual_threshold"] or p.distance > m.novelty["distance_threshold"]
