#!/usr/bin/env python3
"""Plots of a segmap-localize output folder (run with Debian's /usr/bin/python3, which has matplotlib).

  position_error_cdf.png  map-query: fraction of all queries localized within a position error,
                          one curve per method (SegMap, Scan Context), as in the paper's Fig. 10;
                          online: per-scan position error of odometry and of the loop-closed trajectory
  trajectory.png          online: ground truth, odometry and the loop-closed trajectory (top view);
                          map-query: ground truth with the localized positions
  pr_curve.png            map-query: precision (within 3 m) against recall over revisit queries over the
                          acceptance threshold (pr_curve.csv), one curve per method, dots at the
                          configured threshold (summary.yaml)
  map.png                 online: top view of map.ply (the corrected segment map, coloured by segment)
                          next to map_reconstruction.ply (the map decoded from the descriptors)
Usage: localize_plots.py OUT_DIR
"""
import csv
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.stderr.write("localize_plots.py: matplotlib is missing (apt-get install python3-matplotlib; "
                     "call /usr/bin/python3); the CSV files are kept\n")
    sys.exit(1)


def read_poses(path):
    out = []
    with open(path) as f:
        for line in f:
            v = [float(x) for x in line.split()]
            if len(v) == 12:
                out.append((v[3], v[7], v[11]))  # cam0: x right, y down, z forward
    return out


def read_ply_xy_rgb(path):
    """x, y and colour (N x 3 in [0, 1]) of the binary PLY files segmap writes (x y z float, rgb uchar,
    segment uint), as numpy arrays: maps have millions of points."""
    import numpy as np
    with open(path, "rb") as f:
        n = 0
        while True:
            raw = f.readline()
            line = raw.decode("ascii", "replace").strip()
            if line.startswith("element vertex"):
                n = int(line.split()[2])
            if line == "end_header" or not raw:
                break
        data = f.read(n * 19)
    dt = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"), ("g", "u1"), ("b", "u1"), ("seg", "<u4")])
    a = np.frombuffer(data, dtype=dt, count=len(data) // 19)
    return a["x"], a["y"], np.stack([a["r"], a["g"], a["b"]], axis=1) / 255.0


def raster_top_view(ax, xs, ys, cs, pixels=900):
    """Top view as an image (each pixel takes the colour of one of its points, white where there is none):
    a scatter of millions of points took 90 s to draw; this takes a second."""
    import numpy as np
    if len(xs) == 0:
        return
    x0, x1, y0, y1 = float(xs.min()), float(xs.max()), float(ys.min()), float(ys.max())
    scale = pixels / max(x1 - x0, y1 - y0, 1e-6)
    w, h = int((x1 - x0) * scale) + 1, int((y1 - y0) * scale) + 1
    img = np.ones((h, w, 3))
    # float32 points against float64 bounds: the farthest point can round onto pixel w (or h); clip it back.
    rows = np.clip(((ys - y0) * scale).astype(int), 0, h - 1)
    cols = np.clip(((xs - x0) * scale).astype(int), 0, w - 1)
    img[rows, cols] = cs
    ax.imshow(img, origin="lower", extent=(x0, x0 + w / scale, y0, y0 + h / scale), interpolation="nearest")


def plot_online_error_cdf(out):
    """Online: CDF of the per-scan position error against the ground truth, odometry vs loop-closed."""
    gt_path = os.path.join(out, "poses_ground_truth.txt")
    if not os.path.exists(gt_path):
        return
    gt = read_poses(gt_path)
    plt.figure(figsize=(6, 4))
    for name, style, label in (("poses_odometry.txt", "r--", "odometry"),
                               ("poses_optimized.txt", "b-", "with loop closures")):
        p = os.path.join(out, name)
        if not os.path.exists(p):
            continue
        est = read_poses(p)
        err = sorted(((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2) ** 0.5
                     for a, b in zip(est, gt))
        if err:
            plt.plot(err, [(i + 1) / len(err) for i in range(len(err))], style,
                     label="%s (median %.2f m)" % (label, err[len(err) // 2]))
    plt.xlabel("position error against the ground truth [m]")
    plt.ylabel("fraction of scans")
    plt.grid(alpha=0.3)
    plt.legend()
    plt.title("position error CDF over the drive")
    plt.tight_layout()
    plt.savefig(os.path.join(out, "position_error_cdf.png"), dpi=120)
    plt.close()


def plot_map(out):
    panels = [(name, title) for name, title in (("map.ply", "segment map (pose-graph corrected)"),
                                                 ("map_reconstruction.ply", "decoded from the descriptors"))
              if os.path.exists(os.path.join(out, name))]
    if not panels:
        return
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 6), squeeze=False)
    for ax, (name, title) in zip(axes[0], panels):
        xs, ys, cs = read_ply_xy_rgb(os.path.join(out, name))
        raster_top_view(ax, xs, ys, cs)
        ax.set_aspect("equal")
        ax.set_title("%s: %s (%d points)" % (name, title, len(xs)), fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "map.png"), dpi=130)
    plt.close(fig)


def plot_pr_curve(out):
    path = os.path.join(out, "pr_curve.csv")
    if not os.path.exists(path):
        return
    rows = list(csv.DictReader(open(path)))
    summary = {}
    sp = os.path.join(out, "summary.yaml")
    if os.path.exists(sp):
        for line in open(sp):
            if ": {threshold: " in line:
                name, rest = line.split(": {", 1)
                summary[name] = dict(p.split(": ", 1) for p in rest.rstrip().rstrip("}").split(", ") if ": " in p)
    prec = next((k for k in (rows[0].keys() if rows else []) if k.startswith("precision_") and k != "precision_1m"),
                "precision_3m")
    plt.figure(figsize=(6, 4.5))
    for m in sorted({r["method"] for r in rows}):
        pts = [(float(r["recall_revisit"]), float(r[prec])) for r in rows
               if r["method"] == m and r["recall_revisit"] and r[prec]]
        if not pts:
            continue
        line, = plt.plot([p[0] for p in pts], [p[1] for p in pts], "-", label=m)
        s = summary.get(m, {})
        try:
            plt.plot([float(s["recall_revisit"])], [float(s[prec])], "o", color=line.get_color())
        except (KeyError, ValueError):
            pass
    plt.xlim(0, 1)
    plt.ylim(0, 1.02)
    plt.xlabel("recall over revisit queries")
    plt.ylabel(prec.replace("_", " within "))
    plt.grid(alpha=0.3)
    plt.legend(loc="lower left")
    plt.title("precision-recall over the acceptance threshold (dots: configured)", fontsize=9)
    plt.tight_layout()
    plt.savefig(os.path.join(out, "pr_curve.png"), dpi=120)
    plt.close()


def main(out):
    rows = list(csv.DictReader(open(os.path.join(out, "localizations.csv"))))
    if rows and "method" in rows[0]:
        methods = sorted({r["method"] for r in rows})
        plt.figure(figsize=(6, 4))
        for m in methods:
            mr = [r for r in rows if r["method"] == m]
            errs = sorted(float(r["error_m"]) for r in mr if r["localized"] == "1" and r["error_m"])
            n = max(1, len(mr))
            xs = [0.0] + errs
            ys = [0.0] + [(i + 1) / n for i in range(len(errs))]
            label = {"segmap": "SegMap (segments)", "scancontext": "Scan Context (nearest map scan)"}.get(m, m)
            plt.step(xs, ys, where="post", label=f"{label}: {len(errs)}/{n}")
        plt.xscale("symlog", linthresh=0.1)
        plt.xlim(0, 50)
        plt.ylim(0, 1)
        plt.xlabel("position error [m]")
        plt.ylabel("fraction of queries localized")
        plt.grid(True, which="both", alpha=0.3)
        plt.legend(loc="lower right")
        plt.tight_layout()
        plt.savefig(os.path.join(out, "position_error_cdf.png"), dpi=120)
        plt.close()
        # Localized positions: the CSV holds velodyne-frame world positions (x, y).
        plt.figure(figsize=(6, 6))
        for m, c in (("segmap", "tab:blue"), ("scancontext", "tab:orange")):
            pts = [(float(r["x"]), float(r["y"])) for r in rows if r["method"] == m and r["localized"] == "1"]
            if pts:
                plt.scatter([p[0] for p in pts], [p[1] for p in pts], s=6, c=c, label=m)
        plt.axis("equal")
        plt.legend()
        plt.title("localized query positions (world x-y)")
        plt.tight_layout()
        plt.savefig(os.path.join(out, "trajectory.png"), dpi=120)
        plt.close()
        plot_pr_curve(out)
    else:
        plt.figure(figsize=(6, 6))
        for name, style in (("poses_ground_truth.txt", "k-"), ("poses_odometry.txt", "r--"),
                            ("poses_optimized.txt", "b-")):
            p = os.path.join(out, name)
            if os.path.exists(p):
                t = read_poses(p)
                plt.plot([q[0] for q in t], [q[2] for q in t], style, lw=1,
                         label=name.replace("poses_", "").replace(".txt", "").replace("_", " "))
        plt.axis("equal")
        plt.xlabel("x [m]")
        plt.ylabel("z [m]")
        plt.legend()
        plt.title("trajectory: odometry vs loop-closed")
        plt.tight_layout()
        plt.savefig(os.path.join(out, "trajectory.png"), dpi=120)
        plt.close()
        plot_online_error_cdf(out)
        plot_map(out)
    print(f"localize_plots.py: plots written to {out}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
