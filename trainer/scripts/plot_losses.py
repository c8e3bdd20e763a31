#!/usr/bin/python3
"""Loss plot of a segmap-train run: classification and scaled reconstruction loss per epoch
(the paper's training figure), training solid and validation dashed, plus accuracy.

usage: plot_losses.py RUN/metrics.csv OUT.png
"""
import csv
import math
import sys


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("plot_losses.py: matplotlib is not installed (apt-get install python3-matplotlib); "
              "no plot drawn, the CSV is complete", file=sys.stderr)
        return 1
    with open(sys.argv[1]) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        print("plot_losses.py: no epochs in " + sys.argv[1], file=sys.stderr)
        return 1
    epoch = [int(r["epoch"]) for r in rows]

    def col(name):
        return [float(r[name]) for r in rows]

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for key, label, color in [("classification_loss", "classification", "C0"),
                              ("reconstruction_loss_scaled", "reconstruction x alpha", "C1"),
                              ("triplet_loss", "triplet", "C2")]:
        for split, style in [("train", "-"), ("val", "--")]:
            y = col(split + "_" + key)
            if all(math.isnan(v) for v in y):
                continue
            ax.plot(epoch, y, style, color=color, label=label + " (" + split + ")")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    ax.legend()
    ax.grid(alpha=0.3)
    for split, style in [("train", "-"), ("val", "--")]:
        y = col(split + "_accuracy")
        if not all(math.isnan(v) for v in y):
            ax2.plot(epoch, y, style, color="C3", label="accuracy (" + split + ")")
    ax2.set_xlabel("epoch")
    ax2.set_ylabel("classification accuracy")
    ax2.set_ylim(0, 1)
    ax2.grid(alpha=0.3)
    if ax2.lines:
        ax2.legend()
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
