#!/usr/bin/python3
"""eigenskill report: draws the paper's figures with matplotlib from what `eigenskill report`
exported (OUT/data/manifest.json) and writes OUT/index.html, a self-contained folder.
usage: report.py OUT"""
import csv
import html
import json
import os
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
    cols = {}
    for i, h in enumerate(header):
        vals = [r[i] for r in body]
        try:
            cols[h] = np.array([float(v) for v in vals])
        except ValueError:
            cols[h] = vals
    return header, cols


def save(fig, name):
    path = os.path.join(FIG, name)
    fig.savefig(path, dpi=110, bbox_inches="tight", pad_inches=0.25)
    plt.close(fig)
    return "figures/" + name


def figure(src, caption, width=None):
    w = f' style="max-width:{width}px"' if width else ""
    return (f'<figure><img src="{html.escape(src)}" alt="{html.escape(caption)}"{w}>'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def table(headers, rows, caption=None):
    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in headers)
    b = "".join("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in r) + "</tr>" for r in rows)
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>"


def unit_label(name, unit):
    return f"{name} [{unit}]" if unit else name


def fmt(v, digits=4):
    return f"{v:.{digits}g}" if isinstance(v, (int, float)) else "–"


# ---- models: summary, spectrum, eigenimages, projections, control vertices and surfaces
for m in manifest["models"]:
    d = os.path.join(OUT, m["folder"])
    label, name = m["label"], m["name"]
    units = dict(zip(m["outputs"], m["units"] or [""] * len(m["outputs"])))
    parts = []
    rows = [["model file", m["file"]], ["controller", m["controller"]], ["training frames", m["frames"]]]
    if m["components"]:
        rows += [["pattern values m", m["dim"]], ["eigenvectors n", m["components"]],
                 ["explained variance", f"{100 * m['explained_variance']:.1f}%"], ["eigenspace", m["solver"]]]
        nv = m["novelty"]
        rows += [["novelty tests look in", f"{nv['components']} eigenvectors"],
                 ["refused when farther from that eigenspace than", fmt(nv["residual_threshold"])],
                 ["… or farther from every training projection than", fmt(nv["distance_threshold"])],
                 ["expected false refusals (genuine frames)",
                  f"{100 * nv['false_refusal']:.2f}% ({nv['check_frames']} check frames)" if nv["check_frames"]
                  else f"{100 * nv['false_refusal']:.2f}% ({nv['folds']}-fold held-out frames)" if nv["folds"]
                  else "– (calibrated on the training frames)"]]
    if m.get("grid"):
        rows.append(["B-spline grid", f"{m['grid']} = {m['rules']} rules"])
    fit = m["fit"]
    rows.append(["controller fit", f"{fit['method']}: {fit['termination']} ({fit['message']})"])
    for i, o in enumerate(m["outputs"]):
        u = f" {units[o]}" if units[o] else ""
        rows.append([f"training RMS {o}", fmt(fit["training_rms"][i]) + u if fit["training_rms"] else "–"])
        if fit["validation_rms"]:
            rows.append([f"expected error {o} ({fit['validation_source']})", fmt(fit["validation_rms"][i]) + u])
        if m.get("holdout"):
            rows.append([f"held-out RMS {o}", fmt(m["holdout"]["rms"][i]) + u])
    for k, sc in enumerate(m.get("scenarios", [])):
        box = ", ".join(f"±{w:.3g}" for w in sc["half_width"])
        rms = ", ".join(fmt(v) for v in sc["validation_rms"]) if sc["validation_rms"] else "–"
        rows.append([f"local scenario {k + 1} (§6): frames within {sc['fraction']:g} of the range",
                     f"{sc['frames']} frames over {box} {'/'.join(units[o] for o in m['outputs'])}; expected error {rms}"])
    if m.get("holdout"):
        h = m["holdout"]
        rows.append(["held-out frames", f"{h['frames']} of {h['data']}"])
        rows.append(["held-out unfamiliar / outside the trained region",
                     f"{100 * h['unfamiliar_fraction']:.1f}% / {100 * h['outside_fraction']:.1f}%"])
    parts.append(table(["", ""], rows, f"{name}: summary"))

    sp = os.path.join(d, "spectrum.csv")
    if os.path.exists(sp):
        _, c = read_csv(sp)
        n = int(m["components"])
        kept, nov = c["kept"] == 1, c["kept"] == 2
        fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
        ax[0].bar(c["index"][kept], c["eigenvalue"][kept], color="#3b6ea5", label=f"controller (n = {n})")
        if nov.any():
            ax[0].bar(c["index"][nov], c["eigenvalue"][nov], color="#8fb3d9", label="novelty tests only")
        ax[0].bar(c["index"][c["kept"] == 0], c["eigenvalue"][c["kept"] == 0], color="#bbbbbb", label="not used")
        ax[0].axvline(n + 0.5, color="#c0392b", ls="--", lw=1, label="cut")
        ax[0].set_yscale("log")
        ax[0].set_xlabel("eigenvector index i")
        ax[0].set_ylabel("eigenvalue (variance of p_i)")
        ax[0].set_title("eigenvalue spectrum")
        ax[0].legend(fontsize=8)
        ax[1].plot(c["index"], 100 * c["cumulative"], "-", color="#c0392b", label="cumulative")
        ax[1].axvline(n + 0.5, color="#c0392b", ls="--", lw=1, label=f"cut at n = {n}: {100 * c['cumulative'][n - 1]:.1f}%")
        ax[1].set_xlabel("number of eigenvectors n")
        ax[1].set_ylabel("explained variance [%]")
        ax[1].set_ylim(0, 100)
        ax[1].set_title("cumulative explained variance")
        ax[1].legend(fontsize=8, loc="lower right")
        parts.append(figure(save(fig, f"{label}_spectrum.png"),
                            f"{name}: the whole eigenvalue spectrum the solver found ({len(c['index'])} values) with the "
                            f"cut after n = {n} marked, and the cumulative explained variance (Fig. 1b, 10a/c)"))
    if m.get("eigenimages"):
        files = ["mean.png"] + m["eigenimages"]
        fig, axes = plt.subplots(1, len(files), figsize=(1.9 * len(files), 2.1))
        for ax, f in zip(np.atleast_1d(axes), files):
            ax.imshow(plt.imread(os.path.join(d, f)), cmap="gray", interpolation="nearest")
            ax.set_title("mean m" if f == "mean.png" else "a" + f.split("_")[1].split(".")[0], fontsize=9)
            ax.axis("off")
        parts.append(figure(save(fig, f"{label}_eigenimages.png"),
                            f"{name}: the mean pattern and the eigenvectors a_1 … a_{len(files) - 1} as images, each "
                            "scaled to its own range (Fig. 1c)"))
    nh = os.path.join(d, "novelty_held_out.csv")
    if os.path.exists(nh) and m.get("novelty"):
        _, c = read_csv(nh)
        nv = m["novelty"]
        fig, ax = plt.subplots(figsize=(5.4, 4.0))
        ax.scatter(c["residual"], c["distance"], s=7, color="#3b6ea5", label="training frames, each held out")
        ax.axvline(nv["residual_threshold"], color="#c0392b", ls="--", lw=1, label="residual threshold")
        ax.axhline(nv["distance_threshold"], color="#e67e22", ls="--", lw=1, label="distance threshold")
        ax.set_xlabel(f"distance from the {nv['components']}-eigenvector space (residual)")
        ax.set_ylabel("distance to the nearest training projection")
        ax.set_title("novelty calibration")
        ax.legend(fontsize=8)
        parts.append(figure(save(fig, f"{label}_novelty.png"),
                            f"{name}: the novelty tests' calibration — each training frame measured in the eigenspace of "
                            f"the folds without it ({nv['folds']}-fold); a new frame beyond either dashed line is refused "
                            f"({100 * nv['false_refusal']:.2f}% of these are)", 560))
    pj = os.path.join(d, "projections.csv")
    if os.path.exists(pj):
        header, c = read_csv(pj)
        comps = [h for h in header if h.startswith("p") and h[1:].isdigit()]
        outs = [h for h in header if h not in comps]
        xs = comps if m["components"] else m["inputs"]
        if len(comps) >= 2 and outs:
            fig, axes = plt.subplots(1, len(outs), figsize=(4.2 * len(outs), 3.5))
            for ax, o in zip(np.atleast_1d(axes), outs):
                s = ax.scatter(c["p1"], c["p2"], c=c[o], s=9, cmap="viridis")
                ax.set_xlabel("p1 (" + xs[0] + ")" if not m["components"] else "p1")
                ax.set_ylabel("p2")
                ax.set_title(f"coloured by {o}")
                fig.colorbar(s, ax=ax, label=unit_label(o, units[o]))
            parts.append(figure(save(fig, f"{label}_projections.png"),
                                f"{name}: the training patterns projected on the first two eigenvectors, coloured by "
                                "each motion value (Fig. 10b/d)"))
        if len(comps) >= 3 and outs:
            fig = plt.figure(figsize=(5.6, 4.6))
            ax = fig.add_subplot(projection="3d")
            s = ax.scatter(c["p1"], c["p2"], c["p3"], c=c[outs[0]], s=6, cmap="viridis")
            ax.set_xlabel("p1")
            ax.set_ylabel("p2")
            ax.set_zlabel("p3", labelpad=8)
            ax.set_box_aspect(None, zoom=0.85)
            fig.colorbar(s, ax=ax, shrink=0.6, pad=0.12, label=unit_label(outs[0], units[outs[0]]))
            parts.append(figure(save(fig, f"{label}_manifold3d.png"),
                                f"{name}: the manifold of the training projections on p1, p2, p3, coloured by "
                                f"{outs[0]} (Fig. 10b/d)", 560))
    cv, cs = os.path.join(d, "control_vertices.csv"), os.path.join(d, "control_surface.csv")
    if os.path.exists(cv) and os.path.exists(cs):
        _, v = read_csv(cv)
        hs, srf = read_csv(cs)
        held = m.get("held", {})
        held_text = ("; " + ", ".join(f"{k} held at {val:.3g}" for k, val in held.items())
                     + " (the term nearest its training mean)") if held else ""
        n = int(round(len(srf["p1"]) ** 0.5))
        for o in [h for h in hs if h not in ("p1", "p2")]:
            fig = plt.figure(figsize=(10.5, 4.2))
            ax = fig.add_subplot(1, 2, 1, projection="3d")
            ax.scatter(v["p1"], v["p2"], v[o], c=v[o], cmap="coolwarm", s=14)
            ax.set_title(f"control vertices of {o}")
            ax2 = fig.add_subplot(1, 2, 2, projection="3d")
            X, Y, Z = (np.array(srf[k]).reshape(n, n) for k in ("p1", "p2", o))
            ax2.plot_surface(X, Y, Z, cmap="coolwarm", linewidth=0)
            ax2.set_title(f"control surface {o}(p1, p2)")
            for a in (ax, ax2):
                a.set_xlabel("p1")
                a.set_ylabel("p2")
                a.set_zlabel(unit_label(o, units[o]), labelpad=8)
                a.set_box_aspect(None, zoom=0.85)
            parts.append(figure(save(fig, f"{label}_control_{o}.png"),
                                f"{name}: the learned control vertices of {o} at their Greville abscissae over the first two "
                                f"eigenvectors, and the control surface (Fig. 11){held_text}"))
    sections.append((f"Model {name} ({m['controller']}) — {label}", "\n".join(parts)))


# ---- experiments
def strip_figure(prefix, outputs, units, title, name):
    """The frames a servo run saw (PREFIX_strip.png, 2 px apart), each labelled with its step,
    the true error before it (where the simulator knew it) and the predicted correction."""
    csvp, png = prefix + ".csv", prefix + "_strip.png"
    if not (os.path.exists(csvp) and os.path.exists(png)):
        return ""
    header, c = read_csv(csvp)
    strip = plt.imread(png)
    k = len(c["step"])
    w = (strip.shape[1] - 2 * (k - 1)) // k
    show = min(k, 8)
    fig, axes = plt.subplots(1, show, figsize=(2.5 * show, 2.8))
    u = "/".join(units) if units else ""
    for i, ax in enumerate(np.atleast_1d(axes)):
        ax.imshow(strip[:, i * (w + 2):i * (w + 2) + w], cmap="gray", interpolation="nearest")
        ax.set_xticks([])
        ax.set_yticks([])
        err = [c["error_" + o][i] for o in outputs if "error_" + o in c]
        act = [c["action_" + o][i] for o in outputs]
        ax.set_title(f"step {int(c['step'][i])}" + (" (stop)" if not c["moved"][i] else ""), fontsize=9)
        lines = []
        if err:
            lines.append("error " + ", ".join(f"{e:.2f}" for e in err))
        lines.append("move " + ", ".join(f"{a:.2f}" for a in act))
        ax.set_xlabel("\n".join(lines), fontsize=7)
    if u:
        fig.suptitle(f"true error before each step and the predicted move [{u}]", fontsize=9, y=1.02)
    body = figure(save(fig, name), title + (f" (first {show} of {k} frames)" if show < k else ""))
    errs = [h for h in header if h.startswith("error_")]
    if errs:
        fig, ax = plt.subplots(figsize=(5.4, 3.1))
        for h in errs:
            o = h[6:]
            ax.plot(c["step"], c[h], "o-", label=unit_label(o, dict(zip(outputs, units)).get(o, "")))
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel("correction step")
        ax.set_ylabel("true error before the step")
        ax.legend(fontsize=8)
        body += figure(save(fig, name.replace(".png", "_errors.png")),
                       "The true pose error before each correction step (known in simulation only; the loop stopped on "
                       "its prediction)", 540)
    return body


def exp_label(folder):
    return os.path.basename(os.path.normpath(folder)).replace(" ", "_")


for e in manifest["experiments"]:
    folder, results = e["folder"], e["results"]
    tag = exp_label(folder)
    if "fig3.json" in results:
        j = json.load(open(os.path.join(folder, "fig3.json")))
        _, c = read_csv(os.path.join(folder, "fig3.csv"))
        fig, axes = plt.subplots(1, 4, figsize=(15, 3.5), sharey=True)
        for ax, key, title in zip(axes, ["true", "b_zero", "c_gd", "d_gd_adapt"],
                                  ["(a) sin(2πx²)", "(b) initial output 0", f"(c) {j['epochs']} epochs, fixed knots",
                                   f"(d) {j['epochs']} epochs, knot adaptation"]):
            ax.plot(c["x"], c["true"], color="#bbb", lw=3, label="y = sin(2πx²)")
            if key != "true":
                ax.plot(c["x"], c[key], color="#c0392b", lw=1.3, label="controller output")
            knots = j["knots_adapted"] if key == "d_gd_adapt" else j["knots_uniform"]
            ax.vlines(knots, -1.15, -1.0, color="k", lw=1, label="interior knots")
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("x")
            ax.legend(fontsize=7, loc="upper left")
        axes[0].set_ylabel("y")
        caption = (f"Fig. 3: order-3 B-splines, {j['basis']} basis functions. Test RMS: (c) {j['c_gd']['rms']:.3e}, "
                   f"(d) {j['d_gd_adapt']['rms']:.3e}; scipy free-knot optimum "
                   f"{j['reference_scipy_n11']['lsq_free_knots_rms']:.3e}")
        rows = [[s["basis"], f"{s['lsq_uniform_rms']:.3e}", f"{s['lsq_adapted_rms']:.3e}", f"{s['gain']:.1f}×"] for s in j["sweep"]]
        sections.append(("Fig. 3 — adaptive interpolation", figure(save(fig, f"{tag}_fig3.png"), caption) +
                         table(["basis functions", "RMS uniform knots", "RMS adapted knots", "gain"], rows,
                               "the gain of knot adaptation (least squares on uniform vs adapted knots)")))
    if "table1.json" in results:
        j = json.load(open(os.path.join(folder, "table1.json")))
        headers = ["displacement"] + [v["name"] for v in j["variants"]]
        rows = []

        def cell_text(c):
            return "×" if c["success_rate"] < 0.5 else f"{c['mean_steps']:.2f} ({100 * c['success_rate']:.0f}%)"
        for i, dname in enumerate(j["directions"]):
            rows.append([dname] + [cell_text(v["cells"][i]) for v in j["variants"]])
        rows.append(["all"] + [cell_text(v["all"]) for v in j["variants"]])
        rows.append(["false stops"] + [f"{v['all']['false_stops']}/{v['all']['trials']}" for v in j["variants"]])
        paper = "; ".join(p["direction"] + " " + "/".join("×" if s is None else f"{s:g}" for s in p["steps"])
                          for p in j["paper"])
        note = (f"<p>Average correction steps to bring the screw under the hole from {j['start_displacement_mm']} mm away "
                f"(tolerance {j['tolerance_mm'][0]} mm), {j['trials_per_direction']} trials per direction, "
                f"{j['training_images']} training images. The loop stops when the predicted correction is inside the "
                "tolerance and the force check finds the head in the hole; success = that stop with the true error "
                "inside the tolerance; a false stop = that stop with the true error outside it. "
                f"× = fewer than half succeeded. Paper (3/5/7 EV): {html.escape(paper)}.</p>")
        body = note + table(headers, rows, "Table 1: required correction steps (success rate)")
        if j.get("fig12_trace"):
            body += strip_figure(j["fig12_trace"], ["dx", "dy"], ["mm", "mm"],
                                 "Fig. 12: the correction sequence — the region of interest the hand camera saw at each step",
                                 f"{tag}_fig12.png")
        roi = os.path.join(folder, "hole_data", "image_00000.png")
        if os.path.exists(roi):
            fig, ax = plt.subplots(figsize=(2.6, 2.6))
            ax.imshow(plt.imread(roi), cmap="gray", interpolation="nearest")
            ax.set_xlabel("x [pixels]")
            ax.set_ylabel("y [pixels]")
            body += figure(save(fig, f"{tag}_roi_example.png"),
                           "Fig. 8/9: a region-of-interest training image (111×103) through the hole", 300)
        sections.append(("Table 1 — visually guided hole search", body))
    if "grasp.json" in results:
        j = json.load(open(os.path.join(folder, "grasp.json")))
        rows = []
        for v in j["variants"]:
            r = [v["name"]]
            for k in ("within_range", "beyond_range_1_5x"):
                c = v[k]
                r.append(f"{100 * c['success_rate']:.0f}% ok, {c['mean_steps']:.2f} steps, {c['false_stops']} false stops, "
                         f"{c.get('refused', 0)} refused (unfamiliar: stopped without moving)")
            rows.append(r)
        body = table(["controller", "starts within the training range", "starts up to 1.5× beyond"], rows,
                     f"Grasp fine-positioning: {j['training_images']} training images, tolerance "
                     + "/".join(f"{t:g}" for t in j["tolerance"]) + " " + "/".join(j["units"]))
        if j.get("trace"):
            body += strip_figure(j["trace"], ["dx", "dy", "dth"], j["units"],
                                 "Grasp fine-positioning: the self-viewing hand camera at each correction step (Fig. 5, 6)",
                                 f"{tag}_grasp_strip.png")
        og = [v for v in j["variants"] if v.get("offgrid", {}).get("frames")]
        if og:  # issue 29: each model's own figures against frames at random poses it was not trained on
            rows = [[v["name"]] + [f"{m:.3g} ({s:.3g})" for m, s in zip(v["offgrid"]["rms"], v["offgrid"]["stated_rms"])] +
                    [f"{100 * v['offgrid']['refused']:.1f}% ({100 * v['offgrid']['stated_refused']:.1f}%)"] for v in og]
            body += table(["controller"] + [f"{o} RMS [{u}]" for o, u in zip(j["outputs"], j["units"])] + ["refused"], rows,
                          f"measured on {og[0]['offgrid']['frames']} frames at random poses within the range "
                          "(stated by the model: validation RMS, false-refusal rate)")
        sections.append(("Grasping with a self-viewing hand camera (§4)", body))
    if "dof.json" in results:
        j = json.load(open(os.path.join(folder, "dof.json")))
        rows = []
        for c in j["cases"]:
            o, sv = c["offgrid"], c["servo"]
            rows.append([",".join(c["outputs"]), f"{c['training_images']} ({c['design']})", c["validation_source"],
                         ", ".join(f"{n} {m:.3g} ({s:.3g})" for n, m, s in zip(c["outputs"], o["rms"], o["stated_rms"])),
                         f"{100 * o['refused']:.1f}% ({100 * o['stated_refused']:.1f}%)",
                         f"{round(sv['success_rate'] * sv['trials'])}/{sv['trials']}, "
                         + (f"{sv['mean_steps']:.2f} steps" if sv["mean_steps"] >= 0 else "–") + f", {sv['false_stops']} false stops"])
        body = table(["axes", "training frames", "stated by", "RMS measured (stated)", "refused", "servo"], rows,
                     f"One skill per set of axes with the defaults, measured on {j['offgrid_frames']} frames at random poses "
                     f"it was not trained on; servo from random starts within {j['start_fraction']:g} of the range")
        fig, ax = plt.subplots(figsize=(7, 3.2))
        x = 0
        ticks, labels = [], []
        for c in j["cases"]:
            r = [m / s if s > 0 else float("nan") for m, s in zip(c["offgrid"]["rms"], c["offgrid"]["stated_rms"])]
            ax.bar(range(x, x + len(r)), r, color="#4a7")
            ax.text(x + (len(r) - 1) / 2, 1.02, f"{len(r)} axes", transform=ax.get_xaxis_transform(), ha="center", fontsize=9)
            ticks += list(range(x, x + len(r)))
            labels += c["outputs"]
            x += len(r) + 1
        ax.axhspan(0.75, 1.25, color="#ddd", zorder=0)
        ax.axhline(1, color="#222", lw=1)
        ax.set_xticks(ticks)
        ax.set_xticklabels(labels, rotation=60, fontsize=8)
        ax.set_ylabel("measured / stated RMS")
        body += figure(save(fig, f"{tag}_dof_honesty.png"),
                       "Does each model keep its promise? Off-grid RMS measured over the RMS it states, per output, for 3, 4 "
                       "and 6 axes (grey: within ±25%)")
        sections.append(("Degrees of freedom — does the skill hold between its training poses?", body))
    if "novelty.json" in results:
        j = json.load(open(os.path.join(folder, "novelty.json")))
        nv, sv = j["novelty"], j["servo"]
        rows = [[c["name"], c["frames"], f"{100 * c['refusal_rate']:.1f}%", c["by_residual"], c["by_distance"],
                 c["description"]] for c in j["classes"]]
        body = (f"<p>{j['scenario']}, {j['training_images']} training images: a frame is refused when it lies farther than "
                f"{nv['residual_threshold']:.4g} from the {nv['components']}-eigenvector space (residual) or farther than "
                f"{nv['distance_threshold']:.4g} from every training projection in it (distance). The thresholds come "
                f"from training frames held out by {nv['folds']}-fold cross-validation; {100 * nv['false_refusal']:.2f}% "
                f"of those are refused — the stated false-refusal rate. Closed loops in the changed scenes: "
                f"{sv['runs']} runs, {sv['moved']} moved at all, {sv['moved_on_refused']} moves on a refused frame.</p>")
        fa = j.get("flipped_accepted", {})
        if fa.get("frames"):
            body += (f"<p>{fa['frames']} flipped frames were accepted; their corrections are those of the mirrored pose "
                     f"(mean error {fa['error_from_mirrored_pose']:.3g} from it, {fa['error_from_true_pose']:.3g} from the true "
                     "pose): the scene is mirror-symmetric, so a mirrored view is a genuine view of another pose.</p>")
        body += table(["frames", "count", "refused", "by residual", "by distance", "what they show"], rows,
                      "refusal at the model's thresholds")
        s = np.array(j["scales"])
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        for c in j["classes"]:
            style = dict(color="#222", lw=2.2) if c["genuine"] else dict(lw=1.1)
            ax[0].plot(s, 100 * np.array(c["refusal_curve"]), label=c["name"], **style)
        ax[0].axvline(1, color="#c0392b", ls="--", lw=1, label="the model's thresholds")
        ax[0].set_xscale("log")
        ax[0].set_xlabel("threshold scale s (both thresholds × s)")
        ax[0].set_ylabel("frames refused [%]")
        ax[0].set_title("refusal over the threshold")
        ax[0].legend(fontsize=7, ncol=2)
        g = next(c for c in j["classes"] if c["genuine"])
        worst = np.min([c["refusal_curve"] for c in j["classes"] if not c["genuine"]], axis=0)
        ax[1].plot(100 * np.array(g["refusal_curve"]), 100 * worst, "-o", ms=3, color="#3b6ea5")
        k = int(np.argmin(np.abs(s - 1)))
        ax[1].plot([100 * g["refusal_curve"][k]], [100 * worst[k]], "o", ms=9, mfc="none", color="#c0392b",
                   label="the model's thresholds")
        ax[1].set_xlabel("genuine frames refused [%]")
        ax[1].set_ylabel("unfamiliar frames refused, worst class [%]")
        ax[1].set_title("trade-off")
        ax[1].legend(fontsize=8, loc="lower right")
        body += figure(save(fig, f"{tag}_novelty_tradeoff.png"),
                       "Novelty: the share of each class refused as both thresholds are scaled (left), and the worst-refused "
                       "unfamiliar class against the genuine frames refused (right); the circle marks the model's thresholds")
        sections.append((f"Novelty detection — {j['scenario']}", body))
    if "servo.json" in results:
        j = json.load(open(os.path.join(folder, "servo.json")))
        rows = [[i, ", ".join(f"{s:.2f}" for s in t["start"]), t["steps"],
                 ", ".join(f"{s:.2f}" for s in t["true_error"]) if t.get("true_error") else "–",
                 "success" if t["success"] else t["outcome"]] for i, t in enumerate(j["trials"])]
        u = "/".join(j.get("units", []))
        body = (f"<p>{j['scenario']} with {html.escape(j['model'])}: success {100 * j['success_rate']:.0f}% of "
                f"{len(j['trials'])} trials, {j['mean_steps_successful']:.2f} correction steps on average, "
                f"{j['false_stops']} false stops; stop rule: {html.escape(j['stop_rule'])}.</p>")
        body += table(["trial", f"start [{u}]", "steps", f"true error at the stop [{u}]", "outcome"], rows, "servo trials")
        for t in j["trials"][:2]:
            if t.get("trace"):
                body += strip_figure(os.path.join(folder, t["trace"]), j["outputs"], j.get("units", []),
                                     f"servo trial {t['trace']}: the frames and the corrections",
                                     f"{tag}_{t['trace']}_strip.png")
        sections.append((f"Servo runs — {tag}", body))

page = ["<!doctype html><html lang=en><head><meta charset=utf-8><title>eigenskill report</title>",
        "<style>body{font-family:sans-serif;max-width:1150px;margin:2em auto;color:#222}"
        "img{max-width:100%;border:1px solid #ddd}figure{margin:1em 0}figcaption{font-size:90%;color:#555}"
        "table{border-collapse:collapse;margin:1em 0}caption{text-align:left;font-weight:bold;margin:.3em 0}"
        "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
        "th{background:#f3f3f3}td:first-child{text-align:left}</style></head><body>",
        "<h1>eigenskill report</h1><p>PCA of raw sensor patterns + an adaptive B-spline fuzzy controller "
        "(Learning Manipulation Skills by Combining PCA Technique and Adaptive Interpolation).</p>"]
page += [f"<section><h2>{html.escape(t)}</h2>{b}</section>" for t, b in sections]
page.append("</body></html>")
open(os.path.join(OUT, "index.html"), "w").write("\n".join(page))
