#!/usr/bin/env bash
# The README's first command: installs dependencies, builds, and runs the SegMap
# pipeline on simulated data, stage by stage, into demo-out/ (or --out DIR).
# Stages that finished before are reused unless --force.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
OUT=demo-out
FORCE=0
QUICK=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --force) FORCE=1; shift ;;
    --quick) QUICK=1; shift ;;
    -h|--help) sed -n '2,4p' "$0" | sed 's/^# \{0,1\}//'
      echo "usage: scripts/demo.sh [--out DIR] [--force] [--quick]"; exit 0 ;;
    *) echo "demo: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
BIN="$ROOT/${SEGMAP_BUILD_DIR:-build}/bin"

stage() { echo; echo "=== [demo] $*"; }
done_marker() { [ "$FORCE" = 0 ] && [ -f "$OUT/.done-$1" ]; }
mark_done() { touch "$OUT/.done-$1"; }

stage "1/2 dependencies and build"
scripts/install-deps.sh
scripts/build.sh

stage "2/2 pipeline"
if [ -x "$BIN/segmap-simulate" ]; then
  PRESET=configs/sim/town-loops.yaml
  [ "$QUICK" = 1 ] && PRESET=configs/sim/tiny.yaml
  if done_marker simulate; then
    echo "simulate: reusing $OUT/sim (use --force to redo)"
  else
    rm -rf "$OUT/sim"
    "$BIN/segmap-simulate" --config "$PRESET" --out "$OUT/sim" --sequence 00
    mark_done simulate
  fi
  "$BIN/segmap-kitti-info" --kitti "$OUT/sim" --sequence 00 | tee "$OUT/sim-info.txt"
else
  echo "The simulator is not built yet: the pipeline stops after the build."
  echo "What exists now: segmap-kitti-info (reads and checks KITTI-format folders), e.g."
  echo "  $BIN/segmap-kitti-info --kitti /path/to/kitti/dataset --sequence 00"
fi
echo
echo "[demo] done; outputs in $OUT"
