#!/usr/bin/python3
"""Plot of segmap-eval scan-pairs' CSVs: top-1 per scan pair and descriptor, and the CDF of ranks.

usage: /usr/bin/python3 experiments/plot_scan_pairs.py OUT_DIR

Reads OUT_DIR/scan_pairs.csv and scan_pair_queries.csv, writes OUT_DIR/scan_pairs.png.
Uses Debian's python3-matplotlib; the CSVs stand on their own.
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
    sys.stderr.write("plot_scan_pairs: matplotlib is missing (apt-get install python3-matplotlib); CSVs are unchanged\n")
    sys.exit(3)


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main(out):
    pairs = read(os.path.join(out, "scan_pairs.csv"))
    queries = read(os.path.join(out, "scan_pair_queries.csv"))
    names = []
    for r in pairs:
        if r["descriptor"] not in names:
            names.append(r["descriptor"])
    labels = []
    top1 = defaultdict(list)
    for r in pairs:
        label = "%s %s\n%s / %s" % (r["dataset"], r["sequence"], r["a"], r["b"])
        if label not in labels:
            labels.append(label)
        top1[r["descriptor"]].append(float(r["top1"]) if int(r["queries"]) else float("nan"))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(max(8, 1.2 * len(labels) + 5), 4.2),
                                   gridspec_kw={"width_ratios": [max(2, len(labels)), 3]})
    width = 0.8 / max(1, len(names))
    for i, n in enumerate(names):
        xs = [k + (i - (len(names) - 1) / 2) * width for k in range(len(labels))]
        ax1.bar(xs, top1[n], width, label=n, color="C%d" % (i % 10))
    chance = [float(r["chance_top1"]) for r in pairs if r["descriptor"] == names[0]]
    ax1.scatter(range(len(labels)), chance, marker="_", s=400, color="k", label="chance", zorder=3)
    ax1.set_xticks(range(len(labels)))
    ax1.set_xticklabels(labels, fontsize=7)
    ax1.set_ylim(0, 1)
    ax1.set_ylabel("top-1 (partner is the nearest descriptor)")
    ax1.set_title("top-1 per scan pair")
    ax1.legend(fontsize=8)
    ranks = defaultdict(list)
    for q in queries:
        ranks[q["descriptor"]].append(int(q["rank"]))
    for i, n in enumerate(names):
        r = sorted(ranks[n])
        if not r:
            continue
        top = max(r)
        xs = list(range(1, top + 1))
        ys = [sum(1 for v in r if v <= x) / len(r) for x in xs]
        ax2.step(xs, ys, where="post", label="%s (%d queries)" % (n, len(r)), color="C%d" % (i % 10))
    ax2.set_xscale("log")
    ax2.set_xlabel("rank of the corresponding segment")
    ax2.set_ylabel("fraction of queries")
    ax2.set_ylim(0, 1)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    ax2.set_title("ranks over all pairs")
    path = os.path.join(out, "scan_pairs.png")
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=130, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.stderr.write(__doc__)
        sys.exit(2)
    main(sys.argv[1])
