#!/usr/bin/env bash
# segmap-localize --mode map-query and examples/python/map_query.py (the same run from Python, scan by scan)
# on the demo's test drive with the demo's model, side by side: their wall times, and whether their per-query
# localizations and summaries agree (OUT/report.md).
#
#   experiments/python_map_query.sh [OUT]       default OUT: /tmp/segmap-python-map-query
#
# Needs a finished scripts/demo.sh (demo-out/sim/test, demo-out/runs/segmap/model.pt). About 2 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-/tmp/segmap-python-map-query}
S=demo-out/sim/test
M=demo-out/runs/segmap/model.pt
CONFIG=configs/localize/sim.yaml
[ -f "$M" ] && [ -d "$S/sequences/00" ] || { echo "python_map_query: run scripts/demo.sh first ($M, $S)" >&2; exit 1; }
rm -rf "$OUT" && mkdir -p "$OUT"
t0=$(date +%s.%N)
SEGMAP_PYTHON=/nonexistent build/bin/segmap-localize --kitti "$S" --sequence 00 --model "$M" --config "$CONFIG" \
  --mode map-query --set map_scans=500 --out "$OUT/cpp" > "$OUT/cpp.log" 2>&1
t1=$(date +%s.%N)
PYTHONPATH=build/python /usr/bin/python3 examples/python/map_query.py --kitti "$S" --model "$M" --config "$CONFIG" \
  --set map_scans=500 --out "$OUT/py" --no-plot > "$OUT/py.log" 2>&1
t2=$(date +%s.%N)
/usr/bin/python3 - "$OUT" "$t0" "$t1" "$t2" <<'PY'
import csv, os, sys
out, t0, t1, t2 = sys.argv[1], *map(float, sys.argv[2:])
cpp = {int(r["query_frame"]): r for r in csv.DictReader(open(f"{out}/cpp/localizations.csv")) if r["method"] == "segmap"}
py = {int(r["query_frame"]): r for r in csv.DictReader(open(f"{out}/py/localizations.csv"))}
line = lambda p: next(l.strip() for l in open(p) if l.startswith("segmap:"))
same_frames = cpp.keys() == py.keys()
flags = sum(cpp[f]["localized"] != py.get(f, {}).get("localized") for f in cpp)
dx = max((abs(float(cpp[f][k]) - float(py[f][k])) for f in cpp if cpp[f]["x"] and f in py for k in "xyz"), default=0)
rows = [("queries (C++, Python)", f"{len(cpp)}, {len(py)}"), ("same query frames", same_frames),
        ("queries whose localized flag differs", flags),
        ("largest position difference of an estimate [m] (C++ prints 4 decimals)", f"{dx:.5f}"),
        ("summary line equal", line(f"{out}/cpp/summary.yaml") == line(f"{out}/py/summary.yaml")),
        ("wall time C++ / Python [s]", f"{t1 - t0:.1f} / {t2 - t1:.1f}")]
text = "| quantity | value |\n| --- | --- |\n" + "".join(f"| {a} | {b} |\n" for a, b in rows)
text += "\n`" + line(f"{out}/py/summary.yaml") + "`\n"
open(f"{out}/report.md.tmp", "w").write(text)
os.replace(f"{out}/report.md.tmp", f"{out}/report.md")
print(text)
ok = same_frames and flags == 0 and dx <= 0.5e-4 + 1e-9 and rows[4][1]
sys.exit(0 if ok else 1)
PY
