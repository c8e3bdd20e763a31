#!/usr/bin/env python3
"""Map-then-query localization from Python, as `segmap-localize --mode map-query` runs it.

The first map_scans scans (after the stride) build the segment map with their true poses; every later
scan is a query placed by the drive's poses, localized against the map and scored against the truth.
Writes OUT/localizations.csv (one row per query), OUT/summary.yaml (the `segmap:` summary line of
segmap-localize's summary.yaml) and OUT/position_error_cdf.png.

    PYTHONPATH=build/python python3 examples/python/map_query.py \
        --kitti demo-out/sim/test --config configs/localize/sim.yaml --set map_scans=500 \
        --model demo-out/runs/segmap/model.pt --out /tmp/pyq
"""
import argparse
import os
import sys
import time

import numpy as np

import segmap
from example_support import progress, write_atomic, write_csv


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kitti", required=True, help="KITTI odometry folder (segmap-simulate writes one)")
    ap.add_argument("--sequence", default="00")
    ap.add_argument("--config", default="", help="segmap-localize config file (configs/localize/*.yaml)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    ap.add_argument("--model", default="", help="TorchScript model (descriptor: cnn); without it: eigen")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args()

    # As segmap-localize: --model means descriptor cnn, before the --set overrides.
    overrides = (["descriptor=cnn"] if args.model else []) + list(args.set)
    cfg = segmap.LocalizeConfig.from_yaml(args.config, overrides)
    system_cfg = cfg.system
    if system_cfg["mode"] != "map-query":
        system_cfg["mode"] = "map-query"
    describer = segmap.CnnDescriber(args.model, cfg.cnn) if cfg.descriptor == "cnn" else segmap.EigenDescriber(cfg.eigen)

    seq = segmap.open_kitti(args.kitti, args.sequence)
    if not seq.has_poses:
        sys.exit(f"{args.kitti}: map-query needs ground-truth poses")
    frames = [int(f) for f in seq.frames[::cfg.scan_stride]]
    if cfg.max_scans > 0:
        frames = frames[:cfg.max_scans]
    n_map = min(len(frames), system_cfg["map_scans"])
    if n_map == 0 or n_map == len(frames):
        sys.exit(f"map_scans = {system_cfg['map_scans']} leaves no map or no queries among {len(frames)} scans")
    system_cfg["map_scans"] = n_map
    min_consistent = system_cfg["localizer.verification.min_consistent"]
    evaluation = cfg.evaluation
    system = segmap.System(system_cfg, describer, evaluate_down_to=min(min_consistent, evaluation["pr_min_consistent"]))

    t0 = time.time()
    for i, f in enumerate(frames[:n_map]):
        scan = seq.read_scan(f, deskew=True)
        pose = seq.pose(f)
        system.process(scan.points, pose, seq.time(f), f, scan.labels, true_pose=pose)
        progress("map", i + 1, n_map, t0, every=50)
    system.finish_map()
    print(f"map: {len(system.map)} segments from {n_map} scans", file=sys.stderr)

    map_poses = np.stack([seq.pose(f) for f in frames[:n_map]])
    query_frames = frames[n_map:]
    query_poses = np.stack([seq.pose(f) for f in query_frames])
    revisits = segmap.classify_revisits(map_poses, query_poses, evaluation)

    os.makedirs(args.out, exist_ok=True)
    rows, outcomes = [], {k: [] for k in ("nearest_map_m", "has_estimate", "score", "error_m", "rotation_error_deg",
                                         "opposite_direction")}
    empty = 0
    t0 = time.time()
    for i, f in enumerate(query_frames):
        scan = seq.read_scan(f, deskew=True)  # the drive's poses are the truth here: its own motion
        truth = seq.pose(f)
        r = system.process(scan.points, truth, seq.time(f), f, scan.labels, true_pose=truth)
        progress("queries", i + 1, len(query_frames), t0, every=50)
        if r.empty_scan:
            empty += 1
            continue
        loc = r.localization
        est = r.T_world_sensor if loc.accepted else None
        outcomes["nearest_map_m"].append(revisits["nearest_map_m"][i])
        outcomes["has_estimate"].append(est is not None)
        outcomes["score"].append(float(loc.clique_size))
        outcomes["error_m"].append(r.error_m if est is not None else 0.0)
        outcomes["rotation_error_deg"].append(r.rotation_error_deg if est is not None else 0.0)
        outcomes["opposite_direction"].append(bool(revisits["opposite_direction"][i]))
        x, y, z = est[:3, 3] if est is not None else (None, None, None)
        rows.append([f, int(r.localized), x, y, z, loc.clique_size, r.error_m if est is not None else None,
                     r.rotation_error_deg if est is not None else None])

    summary = segmap.summarize_queries({k: np.asarray(v) for k, v in outcomes.items()}, min_consistent, True, evaluation)
    write_csv(os.path.join(args.out, "localizations.csv"),
              ["query_frame", "localized", "x", "y", "z", "inliers", "error_m", "rotation_error_deg"], rows)
    text = (f"queries: {summary['queries']}\nempty_scan_queries: {empty}\nrevisit_queries: {summary['revisit']}\n"
            f"segmap: {summary['yaml']}")
    write_atomic(os.path.join(args.out, "summary.yaml"), text)
    print(text, end="")
    if not args.no_plot:
        plot_cdf(os.path.join(args.out, "position_error_cdf.png"),
                 [row[6] for row in rows if row[1] == 1 and row[6] is not None])










def plot_cdf(path, errors):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    e = np.sort(np.asarray(errors, dtype=float))
    fig, ax = plt.subplots(figsize=(6, 4))
    if e.size:
        ax.step(e, np.arange(1, e.size + 1) / e.size, where="post")
    ax.set_xlabel("position error of localized queries [m]")
    ax.set_ylabel("fraction of localized queries")
    ax.set_title(f"map-query from Python: {e.size} localized")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path + ".tmp.png", dpi=120)
    os.replace(path + ".tmp.png", path)


if __name__ == "__main__":
    try:
        main()
    except segmap.Error as e:
        sys.exit(f"map_query.py: {e}")
