#!/usr/bin/python3
"""04 — the whole grasp skill from Python (§4): record the self-viewing hand camera around the goal,
learn the skill, and close the loop from a displaced start until the predicted correction is inside
the tolerance; the frames and the true error per step go to one picture.
usage: PYTHONPATH=build/python /usr/bin/python3 examples/04_python_servo.py [OUT.png]"""
import os
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import eigenskill as es  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "04_python_servo.png"
cell = es.Cell("grasp")
with tempfile.TemporaryDirectory() as data:
    frames = cell.collect(data, grid=[6, 6, 6], range_scale=0.25)  # ±3.75 mm, ±5° around the goal
    model = es.SkillModel.fit(data, components=5, basis=[9, 7, 7, 5, 5])
print(f"recorded {frames} frames; {model.fit_summary['message']}")
tol = np.asarray(cell.spec["tolerance"])
cell.set_displacement(np.array([3.0, -2.5, 4.0]))  # mm, mm, degrees from the goal
seen, errors = [], []
for step in range(20):  # the loop: sense → predict → stop or move
    frame = cell.sense().image
    p = model.predict(frame)
    seen.append(frame)
    errors.append(cell.pose_error())  # the simulator's truth, only to draw it
    if p.status not in ("ok", "outside_trained_region") or np.all(np.abs(p.action) <= tol):
        break
    cell.move(p.action)
final = cell.pose_error()
print(f"stopped after {len(seen) - 1} correction steps ({p.status}); true error {np.round(final, 2)} mm/mm/deg")
fig, axes = plt.subplots(2, len(seen), figsize=(2.4 * len(seen), 4.4), squeeze=False,
                         gridspec_kw={"height_ratios": [3, 2]})
for i, img in enumerate(seen):
    axes[0, i].imshow(img, cmap="gray")
    axes[0, i].set_title(f"step {i}", fontsize=9)
    axes[0, i].axis("off")
gs = axes[1, 0].get_gridspec()
for ax in axes[1, :]:
    ax.remove()
ax = fig.add_subplot(gs[1, :])
e = np.array(errors)
for k, (name, unit) in enumerate(zip(cell.spec["outputs"], cell.spec["units"])):
    ax.plot(e[:, k], "o-", label=f"{name} [{unit}]")
ax.axhline(0, color="k", lw=0.5)
ax.set_xlabel("correction step")
ax.set_ylabel("true error")
ax.legend(fontsize=8)
fig.savefig(out, dpi=100, bbox_inches="tight")
print(f"wrote {out}")
sys.exit(0 if np.all(np.abs(final) <= tol) else 1)
