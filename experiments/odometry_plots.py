#!/usr/bin/env python3
"""Plots of a segmap-odometry output folder (run with Debian's /usr/bin/python3, which has matplotlib).

  trajectory.png   top view of the odometry and, when written, the ground truth (poses_ground_truth.txt)
  errors.png       with ground truth: each step's translation and rotation error against the ground
                   truth's step, and the KITTI devkit's errors by path length (errors_by_length.csv)
  timing.png       milliseconds a scan by phase (de-skew, downsample, ICP, map) and the map's voxels
Usage: odometry_plots.py OUT_DIR
"""
import csv
import glob
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.stderr.write("odometry_plots.py: matplotlib is missing (apt-get install python3-matplotlib; "
                     "call /usr/bin/python3); the CSV files are kept\n")
    sys.exit(1)


def read_poses(path):
    out = []
    with open(path) as f:
        for line in f:
            v = [float(x) for x in line.split()]
            if len(v) == 12:
                out.append((v[3], v[11]))  # cam0: x right, z forward: the top view
    return out


def main(out):
    rows = list(csv.DictReader(open(os.path.join(out, "odometry.csv"))))
    est_files = [p for p in glob.glob(os.path.join(out, "*.txt")) if not p.endswith("poses_ground_truth.txt")]
    gt_path = os.path.join(out, "poses_ground_truth.txt")
    fig, ax = plt.subplots(figsize=(7, 7))
    if os.path.exists(gt_path):
        g = read_poses(gt_path)
        ax.plot([p[0] for p in g], [p[1] for p in g], "k-", lw=1.5, label="ground truth")
    for p in est_files:
        e = read_poses(p)
        ax.plot([q[0] for q in e], [q[1] for q in e], "-", color="tab:blue", lw=1, label="LiDAR odometry")
    ax.set_aspect("equal", "datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m] (cam0: forward)")
    ax.legend()
    ax.set_title("Trajectory (top view)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "trajectory.png"), dpi=120)
    plt.close(fig)

    frames = [int(r["frame"]) for r in rows]
    if "step_translation_error_m" in rows[0]:
        fig, axs = plt.subplots(1, 3, figsize=(15, 4))
        axs[0].plot(frames, [100 * float(r["step_translation_error_m"]) for r in rows], lw=0.8)
        axs[0].set_ylabel("step translation error [cm]")
        axs[1].plot(frames, [float(r["step_rotation_error_deg"]) for r in rows], lw=0.8, color="tab:orange")
        axs[1].set_ylabel("step rotation error [deg]")
        for a in axs[:2]:
            a.set_xlabel("frame")
        bl = os.path.join(out, "errors_by_length.csv")
        if os.path.exists(bl):
            e = [r for r in csv.DictReader(open(bl)) if int(r["segments"]) > 0]
            if e:
                axs[2].plot([float(r["length_m"]) for r in e], [float(r["translation_percent"]) for r in e], "o-")
            axs[2].set_xlabel("path length [m]")
            axs[2].set_ylabel("translation error [%] (KITTI devkit)")
        fig.tight_layout()
        fig.savefig(os.path.join(out, "errors.png"), dpi=120)
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4))
    phases = ["deskew_ms", "downsample_ms", "icp_ms", "map_ms"]
    bottom = [0.0] * len(rows)
    for ph in phases:
        v = [float(r[ph]) for r in rows]
        ax.fill_between(frames, bottom, [b + x for b, x in zip(bottom, v)], step="mid", label=ph[:-3])
        bottom = [b + x for b, x in zip(bottom, v)]
    ax.set_xlabel("frame")
    ax.set_ylabel("ms a scan")
    ax2 = ax.twinx()
    ax2.plot(frames, [int(r["map_voxels"]) for r in rows], "k-", lw=0.8, label="map voxels")
    ax2.set_ylabel("map voxels")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "timing.png"), dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
