#!/usr/bin/python3
"""Plots of segmap-eval's CSV files (roc.csv, kneighbours.csv) as PNG.

usage: /usr/bin/python3 experiments/plot_eval.py EVAL_DIR [--box NAME,NAME]

Uses Debian's python3-matplotlib (and nothing else). The CSVs stand on their own;
this only draws them.
"""
import csv
import os
import sys
from collections import defaultdict

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.stderr.write("plot_eval: matplotlib is missing (apt-get install python3-matplotlib); CSVs are unchanged\n")
    sys.exit(3)


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def atomic_save(fig, path):
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=130, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def style(i):
    """Distinct colour and line style for series i: the 10 default colours, then dashed, dotted..."""
    return {"color": "C%d" % (i % 10), "linestyle": ("-", "--", ":", "-.")[(i // 10) % 4]}


def plot_roc(d):
    rows = read(os.path.join(d, "roc.csv"))
    aucs = read(os.path.join(d, "auc.csv"))
    auc = {r["descriptor"]: float(r["auc"]) for r in aucs}
    curves = defaultdict(lambda: ([], []))
    for r in rows:
        curves[r["descriptor"]][0].append(float(r["false_positive_rate"]))
        curves[r["descriptor"]][1].append(float(r["true_positive_rate"]))
    fig, ax = plt.subplots(figsize=(5.5, 5))
    for i, (name, (fpr, tpr)) in enumerate(curves.items()):
        ax.plot(fpr, tpr, label="%s (AUC %.3f)" % (name, auc.get(name, float("nan"))), **style(i))
    ax.plot([0, 1], [0, 1], color="grey", linestyle=":", linewidth=1, label="chance")
    ax.set_xlabel("false positive rate")
    ax.set_ylabel("true positive rate")
    if aucs:
        ax.set_title("ROC of descriptor distance: %s positive, %s negative pairs"
                     % (aucs[0]["positives"], aucs[0]["negatives"]), fontsize=10)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8 if len(curves) > 6 else None)
    atomic_save(fig, os.path.join(d, "roc.png"))


def plot_kneighbours(d, box_names):
    rows = read(os.path.join(d, "kneighbours.csv"))
    by = defaultdict(list)
    for r in rows:
        by[r["descriptor"]].append(r)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for i, (name, rs) in enumerate(by.items()):
        xs = [(float(r["completeness_lo"]) + float(r["completeness_hi"])) / 2 for r in rs if int(r["count"]) > 0]
        ys = [float(r["median"]) for r in rs if int(r["count"]) > 0]
        ax.plot(xs, ys, marker="o", label=name, **style(i))
    ax.set_yscale("log")
    ax.set_xlabel("segment completeness (observation size / final size)")
    ax.set_ylabel("median number of neighbours to retrieve the match")
    ax.set_title("Retrieval versus segment completeness")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8 if len(by) > 6 else None)
    atomic_save(fig, os.path.join(d, "kneighbours.png"))

    names = [n for n in box_names if n in by] or list(by)[:2]
    fig, axes = plt.subplots(1, len(names), figsize=(5.5 * len(names), 4.5), squeeze=False)
    for ax, name in zip(axes[0], names):
        rs = [r for r in by[name] if int(r["count"]) > 0]
        stats = [{"med": float(r["median"]), "q1": float(r["q1"]), "q3": float(r["q3"]),
                  "whislo": float(r["p5"]), "whishi": float(r["p95"]), "fliers": [],
                  "label": "%.0f%%" % (100 * float(r["completeness_hi"]))} for r in rs]
        ax.bxp(stats, showfliers=False)
        ax.set_yscale("log")
        ax.set_title(name)
        ax.set_xlabel("completeness bin (upper edge)")
        ax.set_ylabel("neighbours needed (5-95 % whiskers)")
        ax.grid(alpha=0.3, which="both")
    atomic_save(fig, os.path.join(d, "kneighbours_box.png"))


def main():
    if len(sys.argv) < 2:
        sys.stderr.write(__doc__)
        sys.exit(2)
    d = sys.argv[1]
    box = []
    if "--box" in sys.argv:
        box = sys.argv[sys.argv.index("--box") + 1].split(",")
    plot_roc(d)
    plot_kneighbours(d, box)


if __name__ == "__main__":
    main()
