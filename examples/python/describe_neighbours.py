#!/usr/bin/env python3
"""Nearest neighbours in descriptor space: which segments does a descriptor find alike?

Runs the segmentation pipeline over the first N scans of a drive (placed with its poses), describes the
segments of the last scan (eigen, or the CNN with --model) and retrieves, for a few of them, their k nearest
neighbours in a SegmentMap of earlier segments:

  --map scan    (default) the segments as they were after an earlier scan (--map-scan, default the middle
                one); a query then usually has an earlier, smaller observation of itself in the map (same id);
  --map tracks  the last observation of every track completed so far (left the local map, stopped growing;
                tracks merged into another segment are left out, their segment lives on under another id).

The queries are last-scan segments taken in turn by class (vehicle, building, other, unknown); within a
class first those with an earlier observation of a different size in the map (matchable, but not trivially
identical), then the largest. Writes OUT/neighbours.png (one row a
query: the query, then its neighbours nearest first, each centred on its own centroid at the row's common
scale, coloured by semantic class) and OUT/neighbours.csv (one row a neighbour).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/describe_neighbours.py \\
        --kitti demo-out/sim/test --sequence 00 --scans 60 --k 5 --queries 4 \\
        --model demo-out/runs/segmap/model.pt --out /tmp/neighbours
"""
import argparse
import os
import sys
import time

import numpy as np

import segmap
from example_support import load_segmentation_config, progress, write_csv

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT_CONFIG = os.path.join(REPO, "configs", "segmentation", "kitti.yaml")

CLASS_ORDER = (1, 2, 0, -1)  # vehicle, building, other, unknown
PLOT_POINTS = 1500  # at most this many points a panel (evenly strided: deterministic)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kitti", required=True, help="KITTI odometry folder with poses (segmap-simulate writes one)")
    ap.add_argument("--sequence", default="00")
    ap.add_argument("--scans", type=int, default=60, help="segment the first N scans (default 60)")
    ap.add_argument("--map", choices=("scan", "tracks"), default="scan",
                    help="map of the segments after an earlier scan (default) or of the completed tracks")
    ap.add_argument("--map-scan", type=int, default=None,
                    help="--map scan: index (0-based, among the N scans) of the earlier scan; default N // 2")
    ap.add_argument("--k", type=int, default=5, help="neighbours a query (default 5)")
    ap.add_argument("--queries", type=int, default=4, help="query segments (default 4)")
    ap.add_argument("--model", default="", help="TorchScript model: the CNN descriptor; without it: eigen")
    ap.add_argument("--config", default=DEFAULT_CONFIG,
                    help="segmentation config (configs/segmentation/*.yaml) or a segmap-localize config "
                         "(configs/localize/*.yaml: its segmentation section); default %(default)s, the "
                         "segmentation configs/localize/sim.yaml also uses")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a segmentation config key (e.g. tracks.min_segment_points=200)")
    ap.add_argument("--out", required=True, help="output folder")
    args = ap.parse_args()
    if args.scans < 2:
        sys.exit("describe_neighbours.py: --scans must be at least 2 (an earlier scan and the last one)")
    if args.k < 1 or args.queries < 1:
        sys.exit("describe_neighbours.py: --k and --queries must be at least 1")

    seg_cfg = load_segmentation_config(args.config, args.set)
    seq = segmap.open_kitti(args.kitti, args.sequence)
    if not seq.has_poses:
        sys.exit(f"describe_neighbours.py: {args.kitti} sequence {args.sequence} has no poses to place the scans")
    frames = [int(f) for f in seq.frames[:args.scans]]
    if len(frames) < 2:
        sys.exit(f"describe_neighbours.py: {len(frames)} scans in the drive, at least 2 needed")
    map_scan = len(frames) // 2 if args.map_scan is None else args.map_scan
    if args.map == "scan" and not 0 <= map_scan < len(frames) - 1:
        sys.exit(f"describe_neighbours.py: --map-scan {map_scan} is not an earlier scan among 0..{len(frames) - 2}")
    describer = segmap.CnnDescriber(args.model) if args.model else segmap.EigenDescriber()
    print(f"describer: {describer}", file=sys.stderr)

    # Segment the scans; keep the map's segments as plain records (the snapshot's points are copied).
    pipeline = segmap.SegmentationPipeline(seg_cfg)
    map_segments, completed = [], []
    t0 = time.time()
    for i, f in enumerate(frames):
        scan = seq.read_scan(f, deskew=True)
        labels = scan.labels if seq.has_labels else None
        result = pipeline.process(scan.points, seq.pose(f), seq.time(f), f, labels)
        completed.extend(t for t in result.completed if t.end != "merged" and t.observations)
        if args.map == "scan" and i == map_scan:
            map_segments = [record(s.id, s, f) for s in pipeline.segments()]
        progress("segmentation", i + 1, len(frames), t0)
    if args.map == "tracks":
        map_segments = [record(t.id, t.observations[-1], t.observations[-1].frame) for t in completed]
    last_frame = frames[-1]
    queries_all = [record(s.id, s, last_frame) for s in pipeline.segments()]
    what = f"the segments after frame {frames[map_scan]}" if args.map == "scan" else "completed tracks"
    print(f"map: {len(map_segments)} segments ({what}); last scan (frame {last_frame}): {len(queries_all)} segments",
          file=sys.stderr)
    if not map_segments or not queries_all:
        sys.exit("describe_neighbours.py: no segments in the map or in the last scan; segment more scans (--scans)")

    # The map: every segment kept (no duplicate replacement), float descriptors (exact distances), points kept.
    map_desc = describer.describe([s["points"] for s in map_segments])
    smap = segmap.SegmentMap(describer.dim, segmap.SegmentMapConfig(
        duplicate_distance_m=0.0, descriptor_storage="float", keep_points=True))
    for s, d in zip(map_segments, map_desc):
        smap.add(s["id"], s["centroid"], d, frame=s["frame"], semantic_class=s["semantic_class"], points=s["points"])
    ids, centroids, classes, map_frames = smap.ids, smap.centroids, smap.semantic_classes, smap.frames

    queries = choose_queries(queries_all, {s["id"]: s for s in map_segments}, args.queries)
    q_desc = describer.describe([q["points"] for q in queries])
    slots, dists = smap.knn(q_desc, args.k)

    rows, panels = [], []
    for qi, q in enumerate(queries):
        row = [(q, None)]
        for rank in range(args.k):
            slot = int(slots[qi, rank])
            if slot < 0:
                break
            nid = int(ids[slot])
            dc = float(np.linalg.norm(centroids[slot] - q["centroid"]))
            rows.append([q["id"], rank + 1, nid, float(dists[qi, rank]), dc, int(map_frames[slot]),
                         class_name(q["semantic_class"]), class_name(int(classes[slot])), int(nid == q["id"])])
            row.append(({"id": nid, "points": np.asarray(smap.points(slot)), "centroid": centroids[slot],
                         "semantic_class": int(classes[slot]), "frame": int(map_frames[slot])},
                        (rank + 1, float(dists[qi, rank]), dc)))
        panels.append(row)
        own = [r[1] for r in rows if r[0] == q["id"] and r[8]]
        print(f"query {q['id']} ({class_name(q['semantic_class'])}, {len(q['points'])} points): "
              + (f"its own earlier observation is neighbour #{own[0]}" if own else
                 "its own earlier observation is not among the neighbours" if q["id"] in ids else
                 "no earlier observation of it in the map"))

    os.makedirs(args.out, exist_ok=True)
    write_csv(os.path.join(args.out, "neighbours.csv"),
              ["query_id", "rank", "neighbour_id", "descriptor_distance", "centroid_distance_m", "neighbour_frame",
               "query_class", "neighbour_class", "same_id"], rows)
    title = (f"{describer.name} descriptor: {len(queries)} segments of frame {last_frame} and their {args.k} nearest "
             f"neighbours among {len(smap)} segments ({what})")
    plot(os.path.join(args.out, "neighbours.png"), panels, args.k, title)
    print(f"wrote {os.path.join(args.out, 'neighbours.png')} and neighbours.csv ({len(rows)} rows)", file=sys.stderr)




def record(seg_id, s, frame):
    """What the map and the plot need of a Segment or an Observation (points copied out of the view)."""
    return {"id": int(seg_id), "points": np.array(s.points, dtype=np.float32), "centroid": np.array(s.centroid),
            "semantic_class": int(s.semantic_class), "frame": int(frame)}


def choose_queries(segments, map_by_id, n):
    """By class in turn (vehicle, building, other, unknown); within a class, segments with an earlier observation
    of a different size in the map first, then the largest (ties: the smaller id)."""
    def key(s):
        m = map_by_id.get(s["id"])
        matchable = m is not None and len(m["points"]) != len(s["points"])
        return (not matchable, -len(s["points"]), s["id"])

    by_class = {c: sorted((s for s in segments if s["semantic_class"] == c), key=key) for c in CLASS_ORDER}
    chosen = []
    while len(chosen) < n and any(by_class.values()):
        for c in CLASS_ORDER:
            if by_class[c] and len(chosen) < n:
                chosen.append(by_class[c].pop(0))
    return chosen


def class_name(c):
    return segmap.segment_class_name(int(c))


def colour(c):
    return np.array(segmap.segment_class_colour(int(c))) / 255.0








def plot(path, panels, k, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    n_rows, n_cols = len(panels), k + 1
    fig = plt.figure(figsize=(2.6 * n_cols, 2.9 * n_rows + 0.6))
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=1 - 0.6 / fig.get_figheight(), wspace=0.0, hspace=0.12)
    for r, row in enumerate(panels):
        query = row[0][0]
        # One scale a row: the largest half-extent about its own centroid of any segment in the row.
        half = max(0.5, max(float(np.abs(s["points"] - s["centroid"]).max()) for s, _ in row))
        for c in range(n_cols):
            ax = fig.add_subplot(n_rows, n_cols, r * n_cols + c + 1, projection="3d")
            if c >= len(row):
                ax.set_axis_off()
                continue
            s, nn = row[c]
            p = s["points"] - s["centroid"]
            if len(p) > PLOT_POINTS:
                p = p[np.linspace(0, len(p) - 1, PLOT_POINTS).astype(int)]
            ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=1.5, c=[colour(s["semantic_class"])], depthshade=False, linewidths=0)
            ax.set_xlim(-half, half)
            ax.set_ylim(-half, half)
            ax.set_zlim(-half, half)
            ax.set_box_aspect((1, 1, 1), zoom=1.1)
            ax.view_init(elev=25, azim=-60)
            ax.set_xticklabels([])
            ax.set_yticklabels([])
            ax.set_zticklabels([])
            if nn is None:
                text = (f"QUERY id {s['id']} ({class_name(s['semantic_class'])})\n"
                        f"frame {s['frame']}, {len(s['points'])} pts\nbox {2 * half:.1f} m wide")
                ax.set_title(text, fontsize=8, fontweight="bold", y=0.97)
            else:
                rank, d, dc = nn
                same = s["id"] == query["id"]
                text = (f"#{rank} id {s['id']} ({class_name(s['semantic_class'])}){' SAME ID' if same else ''}\n"
                        f"d = {d:.3g}, {dc:.1f} m away\nframe {s['frame']}, {len(s['points'])} pts")
                ax.set_title(text, fontsize=8, color="darkgreen" if same else "black", y=0.97)
    handles = [Patch(color=colour(c), label=class_name(c)) for c in (0, 1, 2, -1)]
    fig.legend(handles=handles, loc="upper right", ncol=4, fontsize=8, frameon=False)
    fig.text(0.01, 1 - 0.3 / fig.get_figheight(), title, fontsize=10, va="center")
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)


if __name__ == "__main__":
    try:
        main()
    except segmap.Error as e:
        sys.exit(f"describe_neighbours.py: {e}")
