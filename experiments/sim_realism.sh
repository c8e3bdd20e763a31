#!/usr/bin/env bash
# Realism figures of the simulator next to real KITTI scans (docs/simulator.md):
# points per scan, range histogram, ground returns, points per beam, intensity, the share
# of each class and the segments per scan (configs/segmentation/kitti.yaml's defaults) by class.
# usage: experiments/sim_realism.sh [OUT_DIR]   (needs SEGMAP_KITTI_FIXTURES for the real side)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${SEGMAP_BUILD_DIR:-build}/bin
OUT=${1:-/tmp/segmap-sim-realism}
if [ -n "${SEGMAP_KITTI_FIXTURES:-}" ]; then
  "$BIN/segmap-scan-stats" --kitti "$SEGMAP_KITTI_FIXTURES" --sequence 00
  "$BIN/segmap-scan-stats" --kitti "$SEGMAP_KITTI_FIXTURES" --sequence 08
else
  echo "SEGMAP_KITTI_FIXTURES is not set: simulated figures only" >&2
fi
for preset in town-loops town-reverse; do
  # Resumes (writes nothing) when the folder already holds this preset's run.
  "$BIN/segmap-simulate" --config "configs/sim/$preset.yaml" --out "$OUT/$preset" --quiet
  "$BIN/segmap-scan-stats" --kitti "$OUT/$preset" --every 50
done
