#!/usr/bin/python3
"""Writes OUT/README.md (tables and figures) from the outputs of experiments/localization.sh.

usage: /usr/bin/python3 experiments/localization_report.py OUT

Every number comes from a file segmap-localize wrote (summary.yaml, pr_curve.csv,
localizations.csv); every command is in OUT/commands.txt. Figures need matplotlib
(Debian's python3-matplotlib); without it the tables are still written.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from demo_report import read_csv, read_summary_yaml as read_summary  # noqa: E402

DRIVES = [("loops", "town-loops (same-direction revisits)"),
          ("reverse", "town-reverse (opposite-direction revisits)"),
          ("kitti00", "KITTI 00 (same-direction revisits)"),
          ("kitti08", "KITTI 08 (opposite-direction revisits)")]
# (run folder, method key in its summary, label); the first run that has the method wins.
METHODS = [("cnn", "segmap", "SegMap CNN"),
           ("segmini", "segmap", "SegMini"),
           ("eigen", "segmap", "eigenvalue"),
           ("cnn", "scancontext", "Scan Context"),
           ("eigen", "scancontext", "Scan Context"),
           ("cnn", "scancontext_icp", "Scan Context + ICP"),
           ("eigen", "scancontext_icp", "Scan Context + ICP")]


def fnum(x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if v == v else None


def fmt(x, f="%.3f"):
    v = fnum(x)
    return "-" if v is None else f % v


def methods_of(out, drive):
    """[(label, run dir, key, summary)] of the methods present for a drive."""
    seen, res = set(), []
    for run, key, label in METHODS:
        d = os.path.join(out, drive, run)
        s = read_summary(os.path.join(d, "summary.yaml"))
        if label in seen or key + ".recall_revisit" not in s:
            continue
        seen.add(label)
        res.append((label, d, key, s))
    return res


def best_at_precision(d, key, p=0.99):
    """Highest recall over revisits on the method's PR curve at precision (3 m) >= p, and its threshold."""
    best = None
    for r in read_csv(os.path.join(d, "pr_curve.csv")):
        if r["method"] != key:
            continue
        rc, pc = fnum(r["recall_revisit"]), fnum(r["precision_3m"])
        if rc is not None and pc is not None and pc >= p and (best is None or rc > best[0]):
            best = (rc, r["threshold"])
    return "-" if best is None else "%.3f (%s)" % best


def targets(ms):
    """The issue's head-to-head targets, SegMap CNN against Scan Context."""
    by = {m[0]: m[3] for m in ms}
    cnn, sc = by.get("SegMap CNN"), by.get("Scan Context")
    if not cnn or not sc:
        return []
    rc, rs = fnum(cnn.get("segmap.recall_revisit")), fnum(sc.get("scancontext.recall_revisit"))
    pc = fnum(cnn.get("segmap.precision_3m"))
    ec, es = fnum(cnn.get("segmap.median_error_m")), fnum(sc.get("scancontext.median_error_m"))
    rows = []
    if rc is not None and rs is not None:
        if rs > 0.94:
            ok = (1 - rc) <= 0.5 * (1 - rs)
            rows.append(("misses over revisits at most half of Scan Context's (it is above 0.94)",
                         "%.3f vs %.3f allowed" % (1 - rc, 0.5 * (1 - rs)), ok))
        else:
            ok = rc >= rs + 0.06
            rows.append(("recall over revisits at least Scan Context's + 0.06",
                         "%.3f vs %.3f needed" % (rc, rs + 0.06), ok))
    if pc is not None:
        rows.append(("precision (within 3 m) at least 0.99", "%.4f" % pc, pc >= 0.99))
    if ec is not None and es is not None:
        rows.append(("median position error at most a third of Scan Context's",
                     "%.3f m vs %.3f m allowed" % (ec, es / 3), ec <= es / 3))
    return rows


def figures(out, present, lines):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        lines.append("\n(matplotlib missing: no figures; apt-get install python3-matplotlib)\n")
        return []
    figs = []
    # Recall over revisit queries, bars per drive and method.
    labels = []
    for _, ms in present:
        for m in ms:
            if m[0] not in labels:
                labels.append(m[0])
    if present:
        fig, ax = plt.subplots(figsize=(1.8 + 1.6 * len(present) * max(1, len(labels)) / 3, 4))
        w = 0.8 / max(1, len(labels))
        for j, lab in enumerate(labels):
            xs, ys = [], []
            for i, (drive, ms) in enumerate(present):
                for m in ms:
                    if m[0] == lab:
                        v = fnum(m[3].get(m[2] + ".recall_revisit"))
                        xs.append(i + (j - (len(labels) - 1) / 2) * w)
                        ys.append(v or 0.0)
            bars = ax.bar(xs, ys, w, label=lab)
            for b, y in zip(bars, ys):
                ax.text(b.get_x() + b.get_width() / 2, y + 0.01, "%.3f" % y, ha="center", fontsize=7, rotation=90)
        ax.set_xticks(range(len(present)))
        ax.set_xticklabels([d for d, _ in present])
        ax.set_ylim(0, 1.3)
        ax.set_ylabel("recall over revisit queries (within 3 m)")
        ax.legend(fontsize=7, loc="upper right", ncol=2)
        ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(out, "recall_revisit.png"), dpi=120)
        plt.close(fig)
        figs.append(("recall_revisit.png", "Recall over revisit queries (5 m), per drive and method"))
    for drive, ms in present:
        # Precision-recall curves over the acceptance threshold.
        fig, ax = plt.subplots(figsize=(6, 4.5))
        for label, d, key, s in ms:
            rows = [r for r in read_csv(os.path.join(d, "pr_curve.csv")) if r["method"] == key]
            pts = [(fnum(r["recall_revisit"]), fnum(r["precision_3m"])) for r in rows]
            pts = [p for p in pts if p[0] is not None and p[1] is not None]
            if not pts:
                continue
            line, = ax.plot([p[0] for p in pts], [p[1] for p in pts], "-", lw=1.2, label=label)
            rc, pc = fnum(s.get(key + ".recall_revisit")), fnum(s.get(key + ".precision_3m"))
            if rc is not None and pc is not None:
                ax.plot([rc], [pc], "o", color=line.get_color())
        ax.set_xlabel("recall over revisit queries")
        ax.set_ylabel("precision (within 3 m)")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
        ax.set_title("%s: over the threshold (dots: configured)" % drive, fontsize=9)
        fig.tight_layout()
        name = "pr_%s.png" % drive
        fig.savefig(os.path.join(out, name), dpi=120)
        plt.close(fig)
        figs.append((name, "%s: precision-recall over the verification threshold (SegMap: minimum consistent "
                     "correspondences; Scan Context: distance)" % drive))
        # Position error CDFs over the revisit queries.
        fig, ax = plt.subplots(figsize=(6, 4))
        radius = None
        for label, d, key, s in ms:
            radius = fnum(s.get("evaluation.revisit_radius_m")) or 5.0
            rows = [r for r in read_csv(os.path.join(d, "localizations.csv")) if r["method"] == key]
            rv = [r for r in rows if fnum(r.get("nearest_map_m")) is not None and float(r["nearest_map_m"]) <= radius]
            errs = sorted(float(r["error_m"]) for r in rv if r["localized"] == "1" and fnum(r["error_m"]) is not None)
            n = max(1, len(rv))
            ax.step([0.0] + errs, [0.0] + [(i + 1) / n for i in range(len(errs))], where="post",
                    label="%s: %d/%d" % (label, len(errs), len(rv)))
        ax.set_xscale("symlog", linthresh=0.1)
        ax.set_xlim(0, 50)
        ax.set_ylim(0, 1)
        ax.set_xlabel("position error [m]")
        ax.set_ylabel("fraction of revisit queries localized")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        name = "error_cdf_%s.png" % drive
        fig.savefig(os.path.join(out, name), dpi=120)
        plt.close(fig)
        figs.append((name, "%s: position error CDF over the revisit queries" % drive))
        # Trajectory: the queries' true positions, coloured by the first method's outcome.
        label, d, key, s = ms[0]
        rows = [r for r in read_csv(os.path.join(d, "localizations.csv")) if r["method"] == key and r.get("true_x")]
        if rows:
            fig, ax = plt.subplots(figsize=(6, 6))
            cats = {"correct (within 3 m)": ("tab:green", []), "wrong": ("tab:red", []),
                    "not localized, revisit": ("tab:orange", []), "not localized, no revisit": ("0.7", [])}
            for r in rows:
                p = (float(r["true_x"]), float(r["true_y"]))
                if r["localized"] == "1":
                    cats["correct (within 3 m)" if float(r["error_m"]) <= 3.0 else "wrong"][1].append(p)
                elif float(r["nearest_map_m"]) <= radius:
                    cats["not localized, revisit"][1].append(p)
                else:
                    cats["not localized, no revisit"][1].append(p)
            for name_, (c, pts) in cats.items():
                if pts:
                    ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=4, c=c, label="%s: %d" % (name_, len(pts)))
            ax.set_aspect("equal")
            ax.legend(fontsize=7, markerscale=3)
            ax.set_title("%s queries, %s" % (drive, label), fontsize=9)
            fig.tight_layout()
            name = "queries_%s.png" % drive
            fig.savefig(os.path.join(out, name), dpi=120)
            plt.close(fig)
            figs.append((name, "%s: query positions (world x-y) by %s's outcome" % (drive, label)))
    return figs


def main():
    if len(sys.argv) != 2:
        sys.stderr.write(__doc__)
        sys.exit(2)
    out = sys.argv[1]
    lines = ["# Localization head-to-head (experiments/localization.sh)", ""]
    if os.path.exists(os.path.join(out, "setting.txt")):
        lines += ["```"] + open(os.path.join(out, "setting.txt")).read().strip().splitlines() + ["```", ""]
    lines += ["Definitions (docs/localization.md, \"Evaluation\"): a query is a *revisit* when its true position is "
              "within 5 m (second figure: 3 m) of a map scan's true position; a localization is *correct* within 3 m "
              "of the truth; recall over revisits = correct revisit queries / revisit queries; recall over all = "
              "correct queries / all queries; same / opposite direction: recall over the revisits whose heading "
              "differs from their nearest map scan's by at most / more than 90 degrees; precision = localizations "
              "within 1 m (3 m) / localizations. Errors are over the localized queries. Scan Context + ICP: Scan Context's matched map scan, "
              "refined by our ICP of the query scan onto it.", ""]
    present = []
    for drive, title in DRIVES:
        ms = methods_of(out, drive)
        if not ms:
            continue
        present.append((drive, ms))
        s0 = ms[0][3]
        lines += ["## Map-query on %s" % title, "",
                  "Map: first %s scans, %s map segments (%s); queries: %s, of them %s revisits within %s m%s, %s within %s m." % (
                      s0.get("map_scans", "-"), s0.get("map_segments", "-"), ms[0][0], s0.get("queries", "-"),
                      s0.get("revisit_queries", "-"), s0.get("evaluation.revisit_radius_m", "-"),
                      " (%s same direction, %s opposite)" % (s0["revisit_queries_same"], s0["revisit_queries_opposite"])
                      if "revisit_queries_same" in s0 and "revisit_queries_opposite" in s0 else "",
                      s0.get("revisit_queries_paper", "-"), s0.get("evaluation.revisit_radius_paper_m", "-")), "",
                  "| method | threshold | recall over revisits (5 m) | (3 m) | same direction | opposite direction "
                  "| recall over all | precision 1 m | precision 3 m "
                  "| median / p90 error [m] | median rotation error [deg] | localized / queries "
                  "| best recall over revisits at precision >= 0.99 (threshold) |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for label, d, key, s in ms:
            g = lambda k: s.get(key + "." + k)
            lines.append("| %s | %s | **%s** | %s | %s | %s | %s | %s | %s | %s / %s | %s | %s / %s | %s |" % (
                label, g("threshold") or "-", fmt(g("recall_revisit")), fmt(g("recall_revisit_paper")),
                fmt(g("recall_revisit_same")), fmt(g("recall_revisit_opposite")), fmt(g("recall_all")), fmt(g("precision_1m"), "%.4f"), fmt(g("precision_3m"), "%.4f"),
                fmt(g("median_error_m")), fmt(g("p90_error_m")), fmt(g("median_rotation_error_deg"), "%.2f"),
                g("localized") or "-", g("queries") or "-", best_at_precision(d, key)))
        t = targets(ms)
        if t:
            lines += ["", "Targets, SegMap CNN against Scan Context:", "",
                      "| target | measured | met |", "| --- | --- | --- |"]
            lines += ["| %s | %s | %s |" % (a, b, "yes" if ok else "**no**") for a, b, ok in t]
        lines.append("")
    if not any(m[0] == "SegMap CNN" for _, ms in present for m in ms):
        lines += ["No CNN model was given (--model): the SegMap CNN rows are missing.", ""]
    on = read_summary(os.path.join(out, "online", "summary.yaml"))
    if on:
        g = on.get
        def red(a, b):
            a, b = fnum(a), fnum(b)
            return "-" if a is None or b is None or b == 0 else "%.2fx" % (a / b)
        lines += ["## Online loop closure (%s)" % g("descriptor", "-"), "",
                  "%s scans, of them %s revisits (within %s m of a scan more than %s s older)." % (
                      g("scans", "-"), g("revisit_scans", "-"), g("revisit_definition.radius_m", "-"),
                      g("revisit_definition.older_than_s", "-")), "",
                  "| loop closures (rejected, gated) | wrong by more than 3 m (worst) | end-point drift, odometry -> loop-closed "
                  "| reduction | mean position error | reduction | KITTI translation error |",
                  "| --- | --- | --- | --- | --- | --- | --- |",
                  "| %s (%s, %s) | %s (%s m) | %s -> %s m | %s | %s -> %s m | %s | %s -> %s %% |" % (
                      g("loop_closures", "-"), g("loop_closures_rejected", "-"), g("loop_closures_gated", "-"),
                      g("closures_wrong.count", "-"), g("closures_wrong.max_error_m", "-"),
                      fmt(g("end_point_drift_m.odometry"), "%.2f"), fmt(g("end_point_drift_m.with_loop_closures"), "%.2f"),
                      red(g("end_point_drift_m.odometry"), g("end_point_drift_m.with_loop_closures")),
                      fmt(g("mean_position_error_m.odometry"), "%.2f"),
                      fmt(g("mean_position_error_m.with_loop_closures"), "%.2f"),
                      red(g("mean_position_error_m.odometry"), g("mean_position_error_m.with_loop_closures")),
                      fmt(g("kitti_errors_odometry.translation_percent")),
                      fmt(g("kitti_errors_with_loop_closures.translation_percent"))), "",
                  "Targets: end-point drift and mean position error both reduced at least 2x, no accepted closure more "
                  "than 3 m wrong.", ""]
    elif os.path.exists(os.path.join(out, "online-skipped.txt")):
        lines += ["## Online loop closure", "", open(os.path.join(out, "online-skipped.txt")).read().strip(), ""]
    figs = figures(out, present, lines)
    if on and os.path.exists(os.path.join(out, "online", "trajectory.png")):
        figs.append(("online/trajectory.png", "Online: ground truth, odometry and the loop-closed trajectory"))
        figs.append(("online/position_error_cdf.png", "Online: position error CDF, odometry against loop-closed"))
    if figs:
        lines += ["## Figures", ""]
        for f, cap in figs:
            lines += ["%s" % cap, "", "![%s](%s)" % (cap, f), ""]
    times = read_csv(os.path.join(out, "times.csv"))
    if times:
        lines += ["## Wall time (shared machine, under load)", "", "| step | s |", "| --- | --- |"]
        lines += ["| %s | %s |" % (r["step"], r["seconds"]) for r in times]
        lines.append("")
    if os.path.exists(os.path.join(out, "commands.txt")):
        lines += ["## Commands", "", "```"] + open(os.path.join(out, "commands.txt")).read().strip().splitlines() + ["```", ""]
    tmp = os.path.join(out, "README.md.tmp")
    with open(tmp, "w") as f:
        f.write("\n".join(lines))
    os.replace(tmp, os.path.join(out, "README.md"))
    print("localization_report.py: %s" % os.path.join(out, "README.md"))


if __name__ == "__main__":
    main()
