#!/usr/bin/python3
"""Retrieval against training steps for a long run: evaluates epoch snapshots of a
segmap-train run with segmap-eval on one test set and writes OUT/curve.csv and OUT/curve.png.

  experiments/long_run_curve.py --data test.h5 --out OUT --steps-per-epoch 300 \
      SNAPSHOT.pt [SNAPSHOT.pt ...]

A snapshot's epoch is read from its file name (epoch-0007.pt, or .../epoch-0007/model.pt). All
snapshots go to one segmap-eval call (the test set is loaded once). A row whose figure is not a
finite number is an error: nothing is plotted from it.
"""
import argparse
import math
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def epoch_of(path):
    m = re.search(r"epoch-(\d+)", path)
    if not m:
        sys.exit(f"long_run_curve: cannot read the epoch from '{path}' (want epoch-NNNN in its path)")
    return int(m.group(1))


def parse_summary(path):
    rows = {}
    with open(path) as f:
        for line in f:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) < 6 or not cells[0].startswith("e") or not cells[0][1:].isdigit():
                continue
            rows[int(cells[0][1:])] = cells
    return rows


def number(cell, what, path):
    try:
        v = float(cell)
    except ValueError:
        sys.exit(f"long_run_curve: {path}: {what} is '{cell}', not a number")
    if not math.isfinite(v):
        sys.exit(f"long_run_curve: {path}: {what} is not finite ({cell})")
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, help="test set (segmap-dataset extract)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--steps-per-epoch", type=int, required=True)
    ap.add_argument("--bin", default=os.path.join(HERE, "..", "build", "bin"))
    ap.add_argument("snapshots", nargs="+")
    a = ap.parse_args()
    snaps = sorted(((epoch_of(p), p) for p in a.snapshots))
    for e, p in snaps:
        if not os.path.isfile(p):
            sys.exit(f"long_run_curve: {p}: no such file")
    eval_dir = os.path.join(a.out, "eval")
    summary = os.path.join(eval_dir, "summary.md")
    if not os.path.isfile(summary):
        cmd = [os.path.join(a.bin, "segmap-eval"), "--data", a.data, "--out", eval_dir]
        for e, p in snaps:
            cmd += ["--model", f"e{e}={p}"]
        print(" ".join(cmd), flush=True)
        subprocess.run(cmd, check=True)
    rows = parse_summary(summary)
    lines = ["epoch,steps,roc_auc,median_k_90_100,median_k_40_50,reconstruction"]
    pts = []
    for e, _ in snaps:
        if e not in rows:
            sys.exit(f"long_run_curve: {summary} has no row for e{e}")
        c = rows[e]
        roc = number(c[2], f"e{e} ROC AUC", summary)
        k90 = number(c[3], f"e{e} median k 90-100 %", summary)
        k40 = number(c[4], f"e{e} median k 40-50 %", summary)
        rec = number(c[5], f"e{e} reconstruction", summary)
        pts.append((e * a.steps_per_epoch, roc, k90, k40, rec))
        lines.append(f"{e},{e * a.steps_per_epoch},{roc},{k90},{k40},{rec}")
    os.makedirs(a.out, exist_ok=True)
    tmp = os.path.join(a.out, "curve.csv.tmp")
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, os.path.join(a.out, "curve.csv"))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    s = [p[0] for p in pts]
    ax[0].plot(s, [p[1] for p in pts], "o-")
    ax[0].set_ylabel("ROC AUC")
    ax[1].plot(s, [p[2] for p in pts], "o-", label="completeness 90-100 %")
    ax[1].plot(s, [p[3] for p in pts], "s-", label="completeness 40-50 %")
    ax[1].set_yscale("log")
    ax[1].set_ylabel("median k")
    ax[1].legend()
    ax[2].plot(s, [p[4] for p in pts], "o-")
    ax[2].set_ylabel("reconstruction ratio")
    for x in ax:
        x.set_xlabel("training steps (batches of 64)")
        x.grid(alpha=0.3)
    fig.suptitle(os.path.basename(a.data))
    fig.tight_layout()
    tmp = os.path.join(a.out, "curve.tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, os.path.join(a.out, "curve.png"))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
