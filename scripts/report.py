#!/usr/bin/python3
"""eigenskill report: draws the paper's figures with matplotlib from what `eigenskill report`
exported (OUT/data/manifest.json) and writes OUT/index.html, a self-contained folder.
usage: report.py OUT"""
import csv
import html
import json
import os
import shutil
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

OUT = sys.argv[1]
FIG = os.path.join(OUT, "figures")
os.makedirs(FIG, exist_ok=True)
manifest = json.load(open(os.path.join(OUT, "data", "manifest.json")))
sections = []  # (title, html)


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = {h: [] for h in header}
    for r in body:
        for h, v in zip(header, r):
            try:
                cols[h].append(float(v))
            except ValueError:
                cols[h].append(v)
    return header, {h: (np.array(v) if all(isinstance(x, float) for x in v) else v) for h, v in cols.items()}


def save(fig, name):
    path = os.path.join(FIG, name)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return "figures/" + name


def img(src, caption, width=None):
    w = f' style="max-width:{width}px"' if width else ""
    return f'<figure><img src="{html.escape(src)}" alt="{html.escape(caption)}"{w}><figcaption>{html.escape(caption)}</figcaption></figure>'


# ---- models: spectrum, eigenimages, projections, control vertices and surface
for m in manifest["models"]:
    d = os.path.join(OUT, m["folder"])
    name = m["name"]
    parts = []
    ev = os.path.join(d, "eigenvalues.csv")
    if os.path.exists(ev):
        _, c = read_csv(ev)
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
        ax[0].bar(c["index"], c["eigenvalue"], color="#3b6ea5")
        ax[0].set_xlabel("eigenvector i")
        ax[0].set_ylabel("eigenvalue")
        ax[0].set_title("eigenvalues")
        ax[1].plot(c["index"], 100 * c["cumulative"], "o-", color="#c0392b")
        ax[1].set_xlabel("number of eigenvectors n")
        ax[1].set_ylabel("explained variance [%]")
        ax[1].set_ylim(0, 100)
        ax[1].set_title("cumulative explained variance")
        parts.append(img(save(fig, f"{name}_spectrum.png"), f"{name}: eigenvalue spectrum and explained variance (Fig. 1b, 10a/c)"))
    if m.get("eigenimages"):
        files = ["mean.png"] + m["eigenimages"]
        fig, axes = plt.subplots(1, len(files), figsize=(1.9 * len(files), 2.0))
        for ax, f in zip(np.atleast_1d(axes), files):
            im = plt.imread(os.path.join(d, f))
            ax.imshow(im, cmap="gray", interpolation="nearest")
            ax.set_title("mean" if f == "mean.png" else "a" + f.split("_")[1].split(".")[0], fontsize=9)
            ax.axis("off")
        parts.append(img(save(fig, f"{name}_eigenimages.png"), f"{name}: mean pattern and the first eigenvectors as images (Fig. 1c)"))
    pj = os.path.join(d, "projections.csv")
    if os.path.exists(pj):
        header, c = read_csv(pj)
        comps = [h for h in header if h.startswith("p") and h[1:].isdigit()]
        outs = [h for h in header if h not in comps]
        if len(comps) >= 2 and outs:
            fig, axes = plt.subplots(1, len(outs), figsize=(4 * len(outs), 3.4))
            for ax, o in zip(np.atleast_1d(axes), outs):
                s = ax.scatter(c["p1"], c["p2"], c=c[o], s=9, cmap="viridis")
                ax.set_xlabel("p1")
                ax.set_ylabel("p2")
                ax.set_title(f"coloured by {o}")
                fig.colorbar(s, ax=ax)
            parts.append(img(save(fig, f"{name}_projections.png"),
                             f"{name}: training patterns projected on the first two eigenvectors (Fig. 10b/d)"))
        if len(comps) >= 3 and outs:
            fig = plt.figure(figsize=(5, 4))
            ax = fig.add_subplot(projection="3d")
            ax.scatter(c["p1"], c["p2"], c["p3"], c=c[outs[0]], s=6, cmap="viridis")
            ax.set_xlabel("p1")
            ax.set_ylabel("p2")
            ax.set_zlabel("p3")
            ax.set_title(f"manifold in the eigenspace, coloured by {outs[0]}")
            parts.append(img(save(fig, f"{name}_manifold3d.png"), f"{name}: projections on the first three eigenvectors (Fig. 10b/d)", 520))
    cv = os.path.join(d, "control_vertices.csv")
    cs = os.path.join(d, "control_surface.csv")
    if os.path.exists(cv) and os.path.exists(cs):
        hv, v = read_csv(cv)
        hs, srf = read_csv(cs)
        o = [h for h in hs if h not in ("p1", "p2")][0]
        fig = plt.figure(figsize=(10, 4))
        ax = fig.add_subplot(1, 2, 1, projection="3d")
        ax.scatter(v["p1"], v["p2"], v[o], c=v[o], cmap="coolwarm", s=14)
        ax.set_title(f"control vertices ({o}) over p1, p2")
        ax.set_xlabel("p1")
        ax.set_ylabel("p2")
        ax2 = fig.add_subplot(1, 2, 2, projection="3d")
        n = int(round(len(srf["p1"]) ** 0.5))
        X, Y, Z = (np.array(srf[k]).reshape(n, n) for k in ("p1", "p2", o))
        ax2.plot_surface(X, Y, Z, cmap="coolwarm", linewidth=0)
        ax2.set_title(f"control surface {o}(p1, p2)")
        ax2.set_xlabel("p1")
        ax2.set_ylabel("p2")
        parts.append(img(save(fig, f"{name}_control.png"),
                         f"{name}: learned control vertices over the first two eigenvectors and the control surface (Fig. 11)"))
    sections.append((f"Model {name} ({m['controller']})", "\n".join(parts)))


# ---- experiments
def table(headers, rows):
    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in headers)
    b = "".join("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>"


for e in manifest["experiments"]:
    f3 = os.path.join(e, "fig3.json")
    if os.path.exists(f3):
        j = json.load(open(f3))
        _, c = read_csv(os.path.join(e, "fig3.csv"))
        fig, axes = plt.subplots(1, 4, figsize=(15, 3.2), sharey=True)
        for ax, key, title in zip(axes, ["true", "b_zero", "c_gd", "d_gd_adapt"],
                                  ["(a) sin(2πx²)", "(b) initial output 0", f"(c) {j['epochs']} epochs, fixed knots",
                                   f"(d) {j['epochs']} epochs, knot adaptation"]):
            ax.plot(c["x"], c["true"], color="#bbb", lw=3, label="sin(2πx²)")
            if key != "true":
                ax.plot(c["x"], c[key], color="#c0392b", lw=1.3, label="controller")
            knots = j["knots_adapted"] if key == "d_gd_adapt" else j["knots_uniform"]
            ax.vlines(knots, -1.15, -1.0, color="k", lw=1)
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("x")
        axes[0].set_ylabel("y")
        caption = (f"Fig. 3: order-3 B-splines, {j['basis']} basis functions (ticks: interior knots). Test RMS: "
                   f"(c) {j['c_gd']['rms']:.3e}, (d) {j['d_gd_adapt']['rms']:.3e}; scipy free-knot optimum 1.188e-03")
        rows = [[s["basis"], f"{s['lsq_uniform_rms']:.3e}", f"{s['lsq_adapted_rms']:.3e}", f"{s['gain']:.1f}×"] for s in j["sweep"]]
        sections.append(("Fig. 3 — adaptive interpolation", img(save(fig, "fig3.png"), caption) +
                         table(["basis functions", "RMS uniform knots", "RMS adapted knots", "gain"], rows)))
    t1 = os.path.join(e, "table1.json")
    if os.path.exists(t1):
        j = json.load(open(t1))
        headers = ["displacement"] + [v["name"] for v in j["variants"]]
        rows = []
        for i, dname in enumerate(j["directions"]):
            r = [dname]
            for v in j["variants"]:
                cell = v["cells"][i]
                r.append("×" if cell["success_rate"] < 0.5 else f"{cell['mean_steps']:.2f} ({100 * cell['success_rate']:.0f}%)")
            rows.append(r)
        note = (f"<p>Average correction steps to bring the screw under the hole from {j['start_displacement_mm']} mm away "
                f"(tolerance {j['tolerance_mm'][0]} mm, insertion verified by force), {j['trials_per_direction']} trials per "
                f"direction, {j['training_images']} training images. × = fewer than half succeeded. Paper: above 5.0/1.4/1.09, "
                "above right 6.86/2.29/1.18, below ×/0.2/0, to the left ×/×/3.64, above left 4.86/2.2/2.7 (3/5/7 EV).</p>")
        body = note + table(headers, rows)
        tr = os.path.join(e, "fig12_trace.csv")
        if os.path.exists(tr):
            header, c = read_csv(tr)
            fig, ax = plt.subplots(figsize=(5, 3))
            steps = np.arange(len(c["step"]))
            for h in header:
                if h.startswith("error_"):
                    ax.plot(steps, c[h], "o-", label=h[6:])
            ax.axhline(0, color="k", lw=0.5)
            ax.set_xlabel("correction step")
            ax.set_ylabel("displacement [mm]")
            ax.legend()
            ax.set_title("correction sequence")
            body += img(save(fig, "fig12_errors.png"), "Fig. 12: the displacement after each correction step", 520)
            strip = tr.replace(".csv", "_strip.png")
            if os.path.exists(strip):
                shutil.copy(strip, os.path.join(FIG, "fig12_strip.png"))
                body += img("figures/fig12_strip.png", "Fig. 12: what the hand camera saw at each step (region of interest)")
        roi = os.path.join(e, "hole_data", "image_00000.png")
        if os.path.exists(roi):
            shutil.copy(roi, os.path.join(FIG, "hole_roi_example.png"))
            body += img("figures/hole_roi_example.png", "Fig. 8/9: a region-of-interest training image (111×103) through the hole", 222)
        sections.append(("Table 1 — visually guided hole search", body))
    gr = os.path.join(e, "grasp.json")
    if os.path.exists(gr):
        j = json.load(open(gr))
        rows = []
        for v in j["variants"]:
            r = [v["name"]]
            for k in ("within_range", "beyond_range_1_5x"):
                c = v[k]
                r.append(f"{100 * c['success_rate']:.0f}% ok, {c['mean_steps']:.2f} steps, final error {c['mean_final_error']:.2f}")
            rows.append(r)
        body = table(["controller", "starts within the training range", "starts up to 1.5× beyond"], rows)
        tr = os.path.join(e, "grasp_trace.csv")
        if os.path.exists(tr.replace(".csv", "_strip.png")):
            shutil.copy(tr.replace(".csv", "_strip.png"), os.path.join(FIG, "grasp_strip.png"))
            body += img("figures/grasp_strip.png", "Grasp fine-positioning: the self-viewing hand camera at each correction step (Fig. 5, 6)")
        sections.append(("Grasping with a self-viewing hand camera (§4)", body))

page = ["<!doctype html><html lang=en><head><meta charset=utf-8><title>eigenskill report</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "img{max-width:100%;border:1px solid #ddd}figure{margin:1em 0}figcaption{font-size:90%;color:#555}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
        "th{background:#f3f3f3}td:first-child{text-align:left}</style></head><body>",
        "<h1>eigenskill report</h1><p>PCA of raw sensor patterns + an adaptive B-spline fuzzy controller "
        "(Learning Manipulation Skills by Combining PCA Technique and Adaptive Interpolation).</p>"]
page += [f"<section><h2>{html.escape(t)}</h2>{b}</section>" for t, b in sections]
page.append("</body></html>")
open(os.path.join(OUT, "index.html"), "w").write("\n".join(page))
