#!/usr/bin/python3
"""Writes DEMO_OUT/report.md from the outputs of scripts/demo.sh (CSV, YAML, PNG).

usage: /usr/bin/python3 experiments/demo_report.py DEMO_OUT

Only the standard library: every number comes from a file the tools wrote, and the
report says which. Also writes DEMO_OUT/key_numbers.csv (name,value) for scripts.
"""
import csv
import os
import re
import sys


def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def read_summary_yaml(path):
    """The flat 'key: value' / 'key: {a: 1, b: 2}' YAML that segmap-localize writes."""
    out = {}
    if not os.path.exists(path):
        return out
    for line in open(path):
        m = re.match(r"^([A-Za-z0-9_]+):\s*(.*)$", line.rstrip())
        if not m:
            continue
        key, value = m.group(1), m.group(2)
        if value.startswith("{"):
            for part in value.strip("{}").split(","):
                if ":" in part:
                    k, v = part.split(":", 1)
                    out[key + "." + k.strip()] = v.strip()
        else:
            out[key] = value
    return out


def num(x, fmt="%.3f"):
    try:
        return fmt % float(x)
    except (TypeError, ValueError):
        return "-"


def revisit_recall(locq, method="segmap"):
    """Recall over revisit queries, split by direction when the summary has it (older ones do not).

    e.g. "0.690 (same direction 0.800 over 489, opposite 0.550 over 462; all queries 0.130)"."""
    g = lambda k: locq.get(method + "." + k)
    split = []
    for key, label in (("same", "same direction"), ("opposite", "opposite")):
        n = g("revisit_" + key)
        if n is None:
            split = []
            break
        split.append("%s %s over %s" % (label, num(g("recall_revisit_" + key)), n) if n != "0"
                     else "no %s revisits" % ("opposite-direction" if key == "opposite" else "same-direction"))
    if all(x.startswith("no ") for x in split):
        split = []  # no revisit queries at all: the recall is "-" anyway
    inner = "; ".join(p for p in (", ".join(split), "all queries " + num(g("recall_all"))) if p)
    return "%s (%s)" % (num(g("recall_revisit")), inner)


def odometry_source(loc):
    src = loc.get("odometry_source")
    if src is None:
        return "-"
    if src != "lidar":
        return "poses file " + os.path.basename(str(src))
    return "LiDAR odometry (%s of %s scans registered, %s degenerate, %s too few points, %s not converged)" % (
        loc.get("odometry.registered", "-"), loc.get("odometry.scans", "-"), loc.get("odometry.degenerate", "-"),
        loc.get("odometry.too_few_points", "-"), loc.get("odometry.not_converged", "-"))


def main():
    if len(sys.argv) != 2:
        sys.stderr.write(__doc__)
        sys.exit(2)
    d = sys.argv[1]
    auc = {r["descriptor"]: r for r in read_csv(os.path.join(d, "eval", "auc.csv"))}
    kn = read_csv(os.path.join(d, "eval", "kneighbours.csv"))
    rec = {r["descriptor"]: r for r in read_csv(os.path.join(d, "eval", "reconstruction.csv"))}
    metrics = read_csv(os.path.join(d, "runs", "segmap", "metrics.csv"))
    sem = read_csv(os.path.join(d, "runs", "segmap", "semantic_metrics.csv"))
    loc = read_summary_yaml(os.path.join(d, "loc", "summary.yaml"))
    locq = read_summary_yaml(os.path.join(d, "locq", "summary.yaml"))
    times = read_csv(os.path.join(d, "stage_times.csv"))

    def median_k(name, lo):
        for r in kn:
            if r["descriptor"] == name and abs(float(r["completeness_lo"]) - lo) < 1e-6 and int(r["count"]) > 0:
                return r["median"]
        return None

    last = metrics[-1] if metrics else {}
    acc_key = next((k for k in last if "val" in k and "acc" in k), None)
    sem_last = sem[-1] if sem else {}
    sem_val = next((sem_last[k] for k in sem_last if "val" in k and "acc" in k), None)
    sem_train = next((sem_last[k] for k in sem_last if "train" in k and "acc" in k), None)

    def drift(s, which):
        return s.get("end_point_drift_m." + which)

    def ratio(a, b):
        try:
            return "%.2fx" % (float(a) / float(b))
        except (TypeError, ValueError, ZeroDivisionError):
            return "-"

    def trained_model():
        """e.g. "segmini, 480 training steps" from the run's config.yaml and metrics.csv."""
        cfg = os.path.join(d, "runs", "segmap", "config.yaml")
        text = open(cfg).read() if os.path.exists(cfg) else ""
        get = lambda key, indent="": (re.search(r"^%s%s:\s*(\S+)" % (indent, key), text, re.M) or [None, None])[1]
        arch = get("architecture", r"\s+")  # under model:
        arch = arch.strip("\"'") if arch else arch
        epochs, batches = get("epochs"), get("max_batches_per_epoch")  # top level (semantic: has its own epochs)
        if arch is None:
            return "-"
        if epochs and batches and batches != "0":
            return "%s, %d training steps (%s x %s)" % (arch, int(epochs) * int(batches), epochs, batches)
        return "%s, %s epochs" % (arch, epochs or "-")

    rows = [
        ("descriptor CNN (architecture, training steps)", trained_model(), "runs/segmap/config.yaml, metrics.csv", "segmap (SegMini: half the filters)"),
        ("ROC AUC, SegMap", num(auc.get("segmap", {}).get("auc")), "eval/auc.csv", "figure only (SegMap clearly above the eigenvalue baseline)"),
        ("ROC AUC, eigenvalue baseline", num(auc.get("eigen", {}).get("auc")), "eval/auc.csv", ""),
        ("median k at completeness 90-100 %, SegMap", num(median_k("segmap", 0.9), "%.1f"), "eval/kneighbours.csv", "about 1 order of magnitude below the baseline"),
        ("median k at completeness 90-100 %, eigen", num(median_k("eigen", 0.9), "%.1f"), "eval/kneighbours.csv", ""),
    ]
    real = {(r["descriptor"], r["class"]): r for r in read_csv(os.path.join(d, "eval-real", "scan_pairs_overall.csv"))}
    if real:
        pairs = read_csv(os.path.join(d, "eval-real", "scan_pairs.csv"))
        n_pairs = len({(r["dataset"], r["sequence"], r["a"], r["b"]) for r in pairs})

        def real_row(name):
            r = real.get((name, "all"), {})
            return "%s / %s / %s" % (num(r.get("top1")), num(r.get("top5")), num(r.get("median_rank"), "%.1f"))
        rows += [
            ("real KITTI scan pairs (%d pairs, %s queries): top-1 / top-5 / median rank, SegMap" % (n_pairs, real.get(("segmap", "all"), {}).get("queries", "-")),
             real_row("segmap"), "eval-real/scan_pairs_overall.csv", ""),
            ("real KITTI scan pairs: top-1 / top-5 / median rank, eigen", real_row("eigen"), "eval-real/scan_pairs_overall.csv", ""),
        ]
    rows += [
        ("classification accuracy (validation, train town)", num(last.get(acc_key)) if acc_key else "-", "runs/segmap/metrics.csv", "0.43 over 2500 classes"),
        ("reconstruction ratio (test drive, 64-d)", num(rec.get("segmap", {}).get("reconstruction_ratio")), "eval/reconstruction.csv", "0.91"),
        ("semantic head accuracy train / validation", "%s / %s" % (num(sem_train), num(sem_val)), "runs/segmap/semantic_metrics.csv", "0.89 / 0.85"),
        ("localization recall over revisit queries (map-query; by direction and over all queries in brackets)",
         revisit_recall(locq), "locq/summary.yaml",
         "recall over revisits; paper: +6 % over LocNet on KITTI 00 (opposite-direction revisits the hard case)"),
        ("map-query: revisit queries (within %s m of a map scan) / all queries" % locq.get("evaluation.revisit_radius_m", "5"),
         "%s / %s" % (locq.get("revisit_queries", "-"), locq.get("queries", "-")), "locq/summary.yaml", ""),
        ("localization precision (map-query: localizations within 3 m)", num(locq.get("segmap.precision_3m"), "%.4f"), "locq/summary.yaml", ""),
        ("median localization error [m]", num(locq.get("segmap.median_error_m")), "locq/summary.yaml", ""),
        ("loop closures (online, SegMap descriptor), of them rejected as outliers", "%s, %s" % (loc.get("loop_closures", "-"), loc.get("loop_closures_rejected", "-")), "loc/summary.yaml", ""),
        ("median loop-closure error [m]", num(loc.get("closure_median_error_m")), "loc/summary.yaml", ""),
        ("odometry of the online run", odometry_source(loc), "loc/summary.yaml", "LOAM (KITTI 00, 08)"),
        ("end-point drift, odometry -> with loop closures [m]", "%s -> %s" % (num(drift(loc, "odometry"), "%.2f"), num(drift(loc, "with_loop_closures"), "%.2f")), "loc/summary.yaml", ""),
        ("drift reduction (end point)", ratio(drift(loc, "odometry"), drift(loc, "with_loop_closures")), "loc/summary.yaml", "up to 2x"),
        ("mean position error over the drive, odometry -> with loop closures [m]", "%s -> %s" % (num(loc.get("mean_position_error_m.odometry"), "%.2f"), num(loc.get("mean_position_error_m.with_loop_closures"), "%.2f")), "loc/summary.yaml", ""),
        ("KITTI translation error, odometry -> with closures [%]", "%s -> %s" % (num(loc.get("kitti_errors_odometry.translation_percent")), num(loc.get("kitti_errors_with_loop_closures.translation_percent"))), "loc/summary.yaml", ""),
        ("segment map size [segments]", loc.get("map_segments", "-"), "loc/summary.yaml", "1341 (KITTI 00)"),
        ("pipeline rate, one robot, CPU [Hz]", num(loc.get("rate_hz"), "%.1f"), "loc/summary.yaml", "10.5 (five robots, GPU)"),
    ]
    for k in ("map_compression", "compression", "map_bytes_per_segment"):
        if k in loc:
            rows.append(("segment map compression (raw points / descriptors)", num(loc[k], "%.1fx"), "loc/summary.yaml", "43.5x (55.2x without vehicles)"))
            break
    if "map_export.points" in loc:
        rows.append(("map points: segments -> decoded", "%s -> %s" % (loc["map_export.points"], loc.get("map_export.reconstruction_points", "-")), "loc/map.ply, loc/map_reconstruction.ply", ""))
    if "map_export.mesh_triangles" in loc:
        rows.append(("decoded map as a mesh (coloured by semantic class): triangles, segments", "%s, %s of %s" % (loc["map_export.mesh_triangles"], loc.get("map_export.mesh_segments", "-"), loc.get("map_export.segments", "-")), "loc/map_mesh.ply", ""))

    lines = ["# SegMap demo report", "",
             "Everything below was produced by `scripts/demo.sh` on simulated towns (`segmap-simulate`), "
             "on this machine's CPU. Each number names the file it comes from.", "",
             "## Key numbers", "", "| quantity | this run | source | paper (KITTI) |", "| --- | --- | --- | --- |"]
    for name, value, src, paper in rows:
        lines.append("| %s | %s | `%s` | %s |" % (name, value, src, paper))
    if os.path.exists(os.path.join(d, "loc", "viewer", "index.html")):
        v = lambda k: loc.get("viewer." + k, "-")
        lines += ["", "## 3D viewer", "",
                  "Open [`loc/viewer/index.html`](loc/viewer/index.html) in a browser (offline, from the file; "
                  "docs/viewer.md): the segment map coloured by segment, semantic class or height, the decoded "
                  "reconstruction and mesh, the ground-truth, odometry and corrected trajectories, the loop closures "
                  "coloured by their error, a timeline that replays the drive, and a click on a segment for its id, "
                  "class, size and observations. It holds %s segments, %s of the map's %s points, %s of %s decoded "
                  "points, %s of %s mesh triangles and %s closures (%s MB, written in %s s; `loc/summary.yaml`, "
                  "`viewer`)." % (v("segments"), v("points"), v("points_total"), v("reconstruction_points"),
                                  v("reconstruction_total"), v("mesh_triangles"), v("mesh_triangles_total"),
                                  v("closures"), v("MB"), v("write_s"))]
    lines += ["", "## Stage wall times", "", "| stage | seconds |", "| --- | --- |"]
    for r in times:
        lines.append("| %s | %s |" % (r["stage"], r["seconds"]))
    figures = [
        ("eval/roc.png", "ROC of descriptor distances (test drive): SegMap against the eigenvalue baseline"),
        ("eval/kneighbours.png", "Neighbours needed to retrieve the correct segment versus segment completeness (median, log scale)"),
        ("eval/kneighbours_box.png", "The same as box plots"),
        ("eval-real/scan_pairs.png", "Real KITTI scan pairs: top-1 per pair and the ranks of the corresponding segments"),
        ("runs/segmap/loss.png", "Training: classification and scaled reconstruction loss"),
        ("loc/trajectory.png", "Test drive: ground truth, odometry, and with SegMap loop closures"),
        ("loc/position_error_cdf.png", "Online: position error CDF over the test drive, odometry against loop-closed"),
        ("locq/position_error_cdf.png", "Global localization (map-query): fraction of queries localized within a position error"),
        ("loc/map.png", "The segment map after loop closure (loc/map.ply) and the map decoded from its descriptors (loc/map_reconstruction.ply)"),
    ]
    lines += ["", "## Figures", ""]
    for path, caption in figures:
        if os.path.exists(os.path.join(d, path)):
            lines += ["### " + caption, "", "![%s](%s)" % (caption, path), ""]
    summary = os.path.join(d, "eval", "summary.md")
    if os.path.exists(summary):
        lines += ["## Descriptor evaluation (eval/summary.md)", ""]
        lines += [l.rstrip("\n") for l in open(summary) if not l.startswith("# ")]
    real_md = os.path.join(d, "eval-real", "scan_pairs.md")
    if os.path.exists(real_md):
        lines += ["", "## Real KITTI scan pairs (eval-real/scan_pairs.md)", ""]
        lines += [l.rstrip("\n") for l in open(real_md) if not l.startswith("# ")]
    plys = []
    for root, _, files in os.walk(d):
        plys += [os.path.relpath(os.path.join(root, f), d) for f in files if f.endswith(".ply")]
    if plys:
        lines += ["", "## Point clouds", ""] + ["- `%s`" % p for p in sorted(plys)]
    tmp = os.path.join(d, "report.md.tmp")
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, os.path.join(d, "report.md"))
    with open(os.path.join(d, "key_numbers.csv.tmp"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["quantity", "value", "source"])
        for name, value, src, _ in rows:
            w.writerow([name, value, src])
    os.replace(os.path.join(d, "key_numbers.csv.tmp"), os.path.join(d, "key_numbers.csv"))
    print("wrote %s" % os.path.join(d, "report.md"))


if __name__ == "__main__":
    main()
