#!/usr/bin/env bash
# check_demo.sh SOURCE_DIR OUT: runs scripts/demo.sh --quick into OUT (fresh) and checks it.
set -uo pipefail
src=$1 out=$2
rm -rf "$out"
if ! "$src/scripts/demo.sh" --quick --no-build --out "$out"; then
  echo "FAIL: scripts/demo.sh --quick exited non-zero"; exit 1
fi
fail=0
check() { if [ -s "$out/$1" ]; then echo "ok: $1"; else echo "FAIL: $1 is missing or empty"; fail=1; fi; }
for f in data/train.h5 data/test.h5 runs/segmap/model.pt runs/segmap/metrics.csv runs/segmap/loss.png \
         eval/roc.csv eval/auc.csv eval/kneighbours.csv eval/summary.md eval/roc.png eval/kneighbours.png \
         eval/kneighbours_box.png loc/summary.yaml loc/localizations.csv loc/trajectory.png \
         loc/map.ply loc/map_reconstruction.ply loc/map_mesh.ply loc/map.png loc/position_error_cdf.png \
         locq/summary.yaml locq/localizations.csv locq/position_error_cdf.png \
         loc/viewer/index.html loc/viewer/data/scene.js loc/viewer/data/0000.js \
         report.md key_numbers.csv stage_times.csv; do
  check "$f"
done
# The report's numbers parse, and SegMap beats chance.
/usr/bin/python3 - "$out" <<'PY' || fail=1
import csv, re, sys
d = sys.argv[1]
rows = {r["quantity"]: r["value"] for r in csv.DictReader(open(d + "/key_numbers.csv"))}
auc = float(rows["ROC AUC, SegMap"])
eigen = float(rows["ROC AUC, eigenvalue baseline"])
rate = float(rows["pipeline rate, one robot, CPU [Hz]"])
print("demo --quick: SegMap AUC %.3f, eigenvalue AUC %.3f, online rate %.1f Hz" % (auc, eigen, rate))
assert 0.5 < auc <= 1.0, "SegMap does not beat chance on ROC AUC"
assert rate > 0
# e.g. "0.690 (same direction 0.800 over 489, opposite 0.550 over 462; all queries 0.130)"
rec = rows["localization recall over revisit queries (map-query; by direction and over all queries in brackets)"]
first = rec.split()[0]
recall = float("nan") if first == "-" else float(first)  # "-": no query revisits the map
recall_all = float(re.search(r"all queries ([0-9.]+)\)", rec).group(1))
assert 0.0 <= recall_all <= 1.0, "recall out of range"
assert first == "-" or 0.0 <= recall <= 1.0, "recall over revisits out of range"
for label in ("same direction", "opposite"):  # absent when no revisit drives that way
    m = re.search(label + r" ([0-9.]+|-) over ([0-9]+)", rec)
    assert m is None or m.group(1) == "-" or 0.0 <= float(m.group(1)) <= 1.0, label + " recall out of range"
print("demo --quick: map-query recall over revisits %.3f (all queries %.3f), median error %s m"
      % (recall, recall_all, rows["median localization error [m]"]))
report = open(d + "/report.md").read()
for fig in ("eval/roc.png", "eval/kneighbours.png", "runs/segmap/loss.png", "loc/trajectory.png", "loc/map.png"):
    assert fig in report, fig + " is not in report.md"
assert "(loc/viewer/index.html)" in report, "report.md does not link the viewer"
import os
real = [k for k in rows if k.startswith("real KITTI scan pairs (")]
if os.environ.get("SEGMAP_KITTI_FIXTURES"):
    # e.g. "0.380 / 0.606 / 2.0": top-1, top-5 and median rank of SegMap on the real scan pairs
    assert real, "SEGMAP_KITTI_FIXTURES is set but the report has no real scan-pair row"
    top1, top5, rank = (float(x) for x in rows[real[0]].split(" / "))
    assert 0.0 <= top1 <= top5 <= 1.0 and rank >= 1.0, "real scan-pair figures out of range: " + rows[real[0]]
    assert "eval-real/scan_pairs.png" in report, "the real scan-pair plot is not in report.md"
    print("demo --quick: real KITTI scan pairs, SegMap top-1 / top-5 / median rank: " + rows[real[0]])
else:
    assert not real, "a real scan-pair row without SEGMAP_KITTI_FIXTURES"
    print("demo --quick: SEGMAP_KITTI_FIXTURES unset: no real scan-pair row (checked)")
PY
# A second run reuses every stage.
if ! "$src/scripts/demo.sh" --quick --no-build --out "$out" > "$out/rerun.log" 2>&1; then
  echo "FAIL: rerun failed"; fail=1
fi
reused=$(grep -c "done before: reusing" "$out/rerun.log")
[ "$reused" -ge 5 ] && echo "ok: rerun reused $reused stages" || { echo "FAIL: rerun reused only $reused stages"; fail=1; }
[ $fail = 0 ] && echo "demo --quick: all checks passed"
exit $fail
