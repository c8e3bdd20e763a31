#!/usr/bin/env python3
"""Report of experiments/city_scale.sh: one row per map size, descriptor and index, pooled over the
query drives (towns 0-2, same day and later day), and Scan Context over the same queries.

  city_report.py OUT     -> OUT/city.csv, OUT/report.md, OUT/city_recall.png, OUT/city_time.png

Definitions (docs/evaluation.md, "A city of towns"): a revisit query lies within 5 m of a map scan;
recall = revisit queries localized within 3 m / revisit queries; precision = localizations within 3 m /
localizations; localized elsewhere = localizations more than 1 km off (in another town); retrieval
recall at k = revisit queries with at least min_consistent (7) segments whose true counterpart is
among their first k retrieved (scan), and query segments with a counterpart retrieved among the first
k / query segments with a counterpart in the map (segment); time = median of the queries' total ms.
"""
import csv
import glob
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from demo_report import read_summary_yaml  # noqa: E402

REVISIT_M, CORRECT_M, ELSEWHERE_M, MIN_CONSISTENT = 5.0, 3.0, 1000.0, 7


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def median(xs):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def ratio(a, b):
    return a / b if b else float("nan")


def score(loc_rows, method):
    """Pooled counts of one method's rows of localizations.csv."""
    r = [x for x in loc_rows if x["method"] == method]
    revisit = [x for x in r if float(x["nearest_map_m"]) <= REVISIT_M]
    loc = [x for x in r if x["localized"] == "1"]
    err = lambda x: float(x["error_m"]) if x["error_m"] not in ("", None) else float("inf")
    non_finite = sum(1 for x in loc if not math.isfinite(err(x)))
    correct = lambda x: x["localized"] == "1" and err(x) <= CORRECT_M
    out = {
        "queries": len(r),
        "revisit_queries": len(revisit),
        "localized": len(loc),
        "recall_revisit": ratio(sum(1 for x in revisit if correct(x)), len(revisit)),
        "precision_3m": ratio(sum(1 for x in loc if err(x) <= CORRECT_M), len(loc)),
        "localized_elsewhere": sum(1 for x in loc if err(x) > ELSEWHERE_M),
        "non_finite_errors": non_finite,
    }
    for d, flag in (("same", "0"), ("opposite", "1")):
        sub = [x for x in revisit if x["opposite_direction"] == flag]
        out["recall_" + d] = ratio(sum(1 for x in sub if correct(x)), len(sub))
    return out


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    table = []
    for cfg_dir in sorted(glob.glob(os.path.join(out, "runs", "s*-*-*"))):
        m = re.match(r"s(\d+)-(\w+)-(\w+)(?:-k(\d+))?$", os.path.basename(cfg_dir))
        if not m:
            continue
        size, desc, index = int(m.group(1)), m.group(2), m.group(3)
        knn = int(m.group(4)) if m.group(4) else 64  # configs/localize/sim.yaml's localizer.knn
        runs = sorted(d for d in glob.glob(os.path.join(cfg_dir, "*")) if os.path.isdir(d) and not d.endswith(".part"))
        if not runs:
            continue
        loc, ret, tim, summaries = [], [], [], []
        for run in runs:
            loc += rows(os.path.join(run, "localizations.csv"))
            ret += rows(os.path.join(run, "retrieval.csv"))
            tim += rows(os.path.join(run, "timings.csv"))
            summaries.append(read_summary_yaml(os.path.join(run, "summary.yaml")))
        s0 = summaries[0]
        base = {"size": size, "index": index, "knn": knn, "runs": len(runs),
                "map_segments": max(int(float(s.get("map_segments", 0))) for s in summaries),
                "memory_bytes_per_segment": float(s0.get("map_memory_bytes_per_segment", "nan"))}
        row = dict(base, method=desc, **score(loc, "segmap"))
        rv = [x for x in ret if x["revisit"] == "1"]
        for k in (8, 16, 64):
            col = "hits_k%d" % k
            if rv and col in rv[0]:
                row["scan_retrieval_k%d" % k] = ratio(sum(1 for x in rv if int(x[col]) >= MIN_CONSISTENT), len(rv))
                row["segment_retrieval_k%d" % k] = ratio(sum(int(x[col]) for x in rv),
                                                         sum(int(x["with_counterpart"]) for x in rv))
        row["median_query_ms"] = median([float(x["total_ms"]) for x in tim])
        row["retrieval_median_ms"] = median([float(x["retrieval_ms"]) for x in tim])
        row["verification_median_ms"] = median([float(x["verification_ms"]) for x in tim])
        table.append(row)
        if any(x["method"] == "scancontext" for x in loc):
            sc = dict(base, method="scancontext", index="brute force", **score(loc, "scancontext"))
            sc["map_segments"] = ""
            sc["knn"] = ""
            sc["memory_bytes_per_segment"] = ""
            sc["median_query_ms"] = median([float(x["baseline_ms"]) for x in tim])
            table.append(sc)
    if not table:
        sys.exit("city_report.py: no finished runs under %s/runs" % out)
    cols = ["size", "method", "index", "knn", "runs", "map_segments", "queries", "revisit_queries", "localized",
            "recall_revisit", "recall_same", "recall_opposite", "precision_3m", "localized_elsewhere",
            "non_finite_errors", "scan_retrieval_k8", "scan_retrieval_k16", "scan_retrieval_k64",
            "segment_retrieval_k8", "segment_retrieval_k16", "segment_retrieval_k64", "median_query_ms",
            "retrieval_median_ms", "verification_median_ms", "memory_bytes_per_segment"]
    fmt = lambda v: ("%.4g" % v) if isinstance(v, float) else str(v)
    tmp = os.path.join(out, "city.csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in table:
            w.writerow([fmt(r.get(c, "")) for c in cols])
    os.replace(tmp, os.path.join(out, "city.csv"))

    towns = rows(os.path.join(out, "towns", "towns.csv"))
    md = ["# A city of towns: global localization against maps of 1 to %d towns" % len(towns), "",
          "`experiments/city_scale.sh %s` (columns: `city.csv`; definitions: docs/evaluation.md, \"A city of towns\")." % out, "",
          "Towns: " + ", ".join("%s (seed %s, %s blocks)" % (t["town"], t["seed"], t["blocks"]) for t in towns) + "; "
          "query drives in " + ", ".join(t["town"] for t in towns if t["queries"] == "1") + ".", ""]
    show = ["size", "method", "index", "knn", "map_segments", "revisit_queries", "recall_revisit", "recall_same",
            "recall_opposite", "precision_3m", "localized_elsewhere", "scan_retrieval_k8", "scan_retrieval_k16",
            "scan_retrieval_k64", "segment_retrieval_k16", "median_query_ms", "memory_bytes_per_segment"]
    md.append("| " + " | ".join(show) + " |")
    md.append("|" + "---|" * len(show))
    for r in sorted(table, key=lambda r: (r["size"], r["method"], str(r["index"]), str(r["knn"]))):
        md.append("| " + " | ".join(fmt(r.get(c, "")) for c in show) + " |")
    md += ["", "![recall against map size](city_recall.png)", "", "![time against map size](city_time.png)", ""]
    tmp = os.path.join(out, "report.md.tmp")
    with open(tmp, "w") as f:
        f.write("\n".join(md))
    os.replace(tmp, os.path.join(out, "report.md"))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    curves = {}
    for r in table:
        curves.setdefault((r["method"], r["index"], r["knn"]), []).append(r)
    for key, fname in (("recall_revisit", "city_recall.png"), ("median_query_ms", "city_time.png")):
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for (method, index, knn), rs in sorted(curves.items(), key=lambda kv: str(kv[0])):
            rs = sorted(rs, key=lambda r: r["size"])
            label = "%s (%s)" % (method, index) if method == "scancontext" else "%s (%s, k %s)" % (method, index, knn)
            ax.plot([r["size"] for r in rs], [r[key] for r in rs], "o-", label=label)
        ax.set_xscale("log")
        ax.set_xlabel("towns in the map")
        ax.set_ylabel("recall over revisit queries (within 3 m)" if key == "recall_revisit" else "median time a query [ms]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out, fname + ".tmp.png"), dpi=110)
        plt.close(fig)
        os.replace(os.path.join(out, fname + ".tmp.png"), os.path.join(out, fname))


if __name__ == "__main__":
    main()
