#!/bin/sh
# Reproduces the localization figures of docs/localization.md and docs/benchmarks.md:
# simulated drives (segmap-simulate), segmap-localize in both modes with the Scan Context
# baseline, plots through Debian's /usr/bin/python3 (python3-matplotlib).
#
#   experiments/localize.sh [BUILD_DIR] [WORK_DIR]     (defaults: build, /tmp/segmap-localize)
set -eu
BUILD=${1:-build}
WORK=${2:-/tmp/segmap-localize}
SRC=$(cd "$(dirname "$0")/.." && pwd)
BIN=$BUILD/bin
mkdir -p "$WORK"

# tiny: ~35 s between the passes, so a 20 s time filter (configs/localize/sim.yaml).
"$BIN/segmap-simulate" --config "$SRC/configs/sim/tiny.yaml" --out "$WORK/sim-tiny" --quiet
"$BIN/segmap-simulate" --config "$SRC/configs/sim/tiny.yaml" --out "$WORK/sim-tiny-drift" --quiet \
  --set odometry.translation_pct=3 --set odometry.rotation_deg_per_m=0.05
"$BIN/segmap-localize" --kitti "$WORK/sim-tiny" --config "$SRC/configs/localize/sim.yaml" \
  --mode map-query --baseline scancontext --out "$WORK/tiny-mq"
"$BIN/segmap-localize" --kitti "$WORK/sim-tiny-drift" --config "$SRC/configs/localize/sim.yaml" \
  --mode online --out "$WORK/tiny-drift-online"

# KITTI 00 / 08 -like towns (several GB of scans each).
"$BIN/segmap-simulate" --config "$SRC/configs/sim/town-loops.yaml" --out "$WORK/sim-loops" --quiet
"$BIN/segmap-simulate" --config "$SRC/configs/sim/town-reverse.yaml" --out "$WORK/sim-rev" --quiet
for town in loops rev; do
  "$BIN/segmap-localize" --kitti "$WORK/sim-$town" --config "$SRC/configs/localize/kitti.yaml" \
    --mode map-query --baseline scancontext --out "$WORK/$town-mq"
  "$BIN/segmap-localize" --kitti "$WORK/sim-$town" --config "$SRC/configs/localize/kitti.yaml" \
    --mode online --out "$WORK/$town-online"
done
grep -H -E "recall|median_error|drift|kitti_errors|rate_hz|loop_closures" "$WORK"/*/summary.yaml
