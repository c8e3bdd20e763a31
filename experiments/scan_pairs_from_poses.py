#!/usr/bin/python3
"""A pair list for segmap-eval scan-pairs from a drive's poses, like the real fixtures' pairs: every
STEP-th scan against the first scans at least NEAR and FAR metres further on, and against its
nearest revisit (a scan more than GAP frames away) when one lies within REVISIT metres.

usage: /usr/bin/python3 experiments/scan_pairs_from_poses.py KITTI_DIR SEQUENCE OUT.txt
           [--step 100] [--near 4.3] [--far 12.9] [--revisit 3.5] [--gap 300]

Only frames that have a scan file are used. Needs Debian's python3-numpy.
"""
import argparse
import os
import sys

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("kitti")
    ap.add_argument("sequence")
    ap.add_argument("out")
    ap.add_argument("--step", type=int, default=100)
    ap.add_argument("--near", type=float, default=4.3)
    ap.add_argument("--far", type=float, default=12.9)
    ap.add_argument("--revisit", type=float, default=3.5)
    ap.add_argument("--gap", type=int, default=300)
    a = ap.parse_args()
    poses = np.loadtxt(os.path.join(a.kitti, "poses", a.sequence + ".txt")).reshape(-1, 3, 4)
    scans = os.path.join(a.kitti, "sequences", a.sequence, "velodyne")
    have = sorted(int(f[:-4]) for f in os.listdir(scans) if f.endswith(".bin"))
    n = min(len(poses), have[-1] + 1)
    present = np.zeros(n, bool)
    present[[f for f in have if f < n]] = True
    t = poses[:n, :, 3]
    lines = ["# segmap-eval scan-pairs list of %s sequence %s, by experiments/scan_pairs_from_poses.py: every %d-th"
             " scan against the scans %.1f and %.1f m on and its nearest revisit within %.1f m."
             % (os.path.basename(os.path.normpath(a.kitti)), a.sequence, a.step, a.near, a.far, a.revisit)]
    for i in range(0, n, a.step):
        if not present[i]:
            continue
        d = np.linalg.norm(t - t[i], axis=1)
        for dist in (a.near, a.far):
            ahead = [j for j in range(i + 1, n) if d[j] >= dist]
            if ahead and present[ahead[0]]:
                lines.append("%s %d %d" % (a.sequence, i, ahead[0]))
        far = (np.abs(np.arange(n) - i) > a.gap) & present
        if far.any():
            r = int(np.argmin(np.where(far, d, np.inf)))
            if d[r] <= a.revisit:
                lines.append("%s %d %d" % (a.sequence, min(i, r), max(i, r)))
    if len(lines) == 1:
        sys.exit("scan_pairs_from_poses: no pairs")
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, a.out)
    print("%s: %d pairs" % (a.out, len(lines) - 1))


if __name__ == "__main__":
    main()
