#!/usr/bin/env bash
# The demo's test drive as a ROS 1 bag: segmap-localize on the KITTI folder, on the bag segmap-convert makes of
# it, and on the KITTI folder made back from the bag; online loop closure (LiDAR odometry) and map-query, then
# a comparison of their closures, trajectories and summaries (OUT/report.md).
#
#   experiments/bag_equality.sh [OUT]       default OUT: /tmp/segmap-bag-equality
#
# Needs a finished scripts/demo.sh (demo-out/sim/test, demo-out/runs/segmap/model.pt) and a build with ROS 1
# (scripts/install-deps.sh --ros). Disk: the bag and the folder made back from it hold 3.5 GB each. About
# 25 minutes on 2 cores. Stages whose outputs exist are not redone.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-/tmp/segmap-bag-equality}
B=build/bin
S=demo-out/sim/test
M=demo-out/runs/segmap/model.pt
CONFIG=configs/localize/sim.yaml
[ -f "$M" ] && [ -d "$S/sequences/00" ] || { echo "bag_equality: run scripts/demo.sh first ($M, $S)" >&2; exit 1; }
mkdir -p "$OUT"

[ -f "$OUT/drive.bag" ] || "$B/segmap-convert" --kitti "$S" --sequence 00 --to bag --out "$OUT/drive.bag"
[ -d "$OUT/back/sequences/00" ] ||
  "$B/segmap-convert" --bag "$OUT/drive.bag" --topic /points --odometry-topic /odom --to kitti --out "$OUT/back"

# The simulated scans are not motion-compensated: the KITTI folder says so in its segmap-simulate stamp, the bag
# (no per-point times) and the folder made from it do not, so they are told.
declare -A SOURCE=(
  [kitti]="--kitti $S --sequence 00"
  [bag]="--bag $OUT/drive.bag --topic /points --odometry-topic /odom --motion-compensated no"
  [back]="--kitti $OUT/back --sequence 00 --motion-compensated no"
)
for name in kitti bag back; do
  # shellcheck disable=SC2086
  [ -f "$OUT/on-$name/summary.yaml" ] ||
    "$B/segmap-localize" ${SOURCE[$name]} --model "$M" --config "$CONFIG" --mode online --odometry lidar \
      --no-plots --no-viewer --out "$OUT/on-$name"
  # shellcheck disable=SC2086
  [ -f "$OUT/mq-$name/summary.yaml" ] ||
    "$B/segmap-localize" ${SOURCE[$name]} --model "$M" --config "$CONFIG" --mode map-query --set map_scans=500 \
      --no-plots --no-viewer --out "$OUT/mq-$name"
done

/usr/bin/python3 - "$OUT" <<'EOF'
import filecmp, sys, yaml
out = sys.argv[1]
def summary(run):
    return yaml.safe_load(open(f"{out}/{run}/summary.yaml"))
def same(a, b, f):
    fa, fb = f"{out}/{a}/{f}", f"{out}/{b}/{f}"
    if filecmp.cmp(fa, fb, shallow=False):
        return "identical"
    ra, rb = open(fa).read().split(), open(fb).read().split()
    if len(ra) != len(rb):
        return f"different ({len(ra)} against {len(rb)} lines)"
    worst, cells = 0.0, 0
    for la, lb in zip(ra, rb):
        for x, y in zip(la.split(","), lb.split(",")):
            if x == y:
                continue
            try:
                worst, cells = max(worst, abs(float(x) - float(y))), cells + 1
            except ValueError:
                return "different (a text field)"
    return f"the same rows; {cells} numbers differ, by at most {worst:.2g}"
lines = ["| run | source | loop closures | wrong | mean position error (m) | map-query localized | correct | median error (m) |",
         "| --- | --- | --- | --- | --- | --- | --- | --- |"]
for name, what in [("kitti", "KITTI folder"), ("bag", "bag"), ("back", "KITTI folder from the bag")]:
    on, mq = summary(f"on-{name}"), summary(f"mq-{name}")
    lines.append(f"| {name} | {what} | {on['loop_closures']} | {on['closures_wrong']['count']} | "
                 f"{on['mean_position_error_m']['with_loop_closures']:.3f} | {mq['segmap']['localized']} | "
                 f"{mq['segmap']['correct']} | {mq['segmap']['median_error_m']:.3f} |")
lines += ["",
          f"- bag against the KITTI folder made from it: online closures {same('on-bag', 'on-back', 'localizations.csv')}, "
          f"trajectory {same('on-bag', 'on-back', 'poses_optimized.txt')}; map-query localizations "
          f"{same('mq-bag', 'mq-back', 'localizations.csv')}",
          f"- bag against the original KITTI folder: map-query localizations {same('mq-bag', 'mq-kitti', 'localizations.csv')}, "
          f"online closures {same('on-bag', 'on-kitti', 'localizations.csv')}"]
open(f"{out}/report.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
