#!/usr/bin/env bash
# The long SegMap training of docs/trainer.md: about two hours on 2 CPU cores.
# Simulates three train towns (the demo's town-loops, town-loops with seed 3, town-reverse with seed 5)
# and the demo's test drive (configs/sim/demo-test.yaml: town-reverse's town, seed 2, never in training), extracts and merges the train
# datasets, trains configs/train/segmap-long.yaml (or CONFIG), and evaluates the model against the
# eigenvalue baseline on the test drive.
#
#   experiments/long_run.sh OUT [--config FILE] [--run NAME] [--set key=value ...]
#
# Outputs: OUT/data/{train-towns,test}.h5, OUT/runs/NAME (default segmap-long: metrics.csv, loss.png,
# model.pt), OUT/eval (summary.md, ROC, k-neighbours; OUT/eval-NAME for another NAME, e.g.
# --config configs/train/segmini-long.yaml --run segmini-long, which reuses the datasets). Every
# stage is reused when its output exists; a killed training resumes from its last checkpoint. Extra
# --set arguments go to segmap-train.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; }
[ $# -ge 1 ] || { usage; exit 2; }
case "$1" in -h|--help) usage; exit 0 ;; esac
OUT=$1; shift
CONFIG=configs/train/segmap-long.yaml
NAME=segmap-long
EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --config) CONFIG=$2; shift 2 ;;
    --run) NAME=$2; shift 2 ;;
    --set) EXTRA+=(--set "$2"); shift 2 ;;
    *) echo "long_run: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done
case "$NAME" in ''|*/*) echo "long_run: --run wants a plain folder name, not '$NAME'" >&2; exit 2 ;; esac
BUILD_DIR=${SEGMAP_BUILD_DIR:-build}
case "$BUILD_DIR" in /*) BIN="$BUILD_DIR/bin" ;; *) BIN="$(pwd)/$BUILD_DIR/bin" ;; esac
for t in segmap-simulate segmap-dataset segmap-train segmap-eval; do
  [ -x "$BIN/$t" ] || { echo "long_run: $BIN/$t is missing (scripts/build.sh)" >&2; exit 1; }
done
mkdir -p "$OUT/data" "$OUT/sim"

town() {  # town NAME simulate-args...: simulated drive -> OUT/data/NAME.h5 (scans deleted afterwards)
  local name=$1; shift
  local h5="$OUT/data/$name.h5" dir="$OUT/sim/$name"
  [ -s "$h5" ] && return 0
  if [ ! -f "$dir/.complete" ]; then
    rm -rf "$dir.tmp"
    "$BIN/segmap-simulate" "$@" --out "$dir.tmp" --sequence 00 --quiet
    touch "$dir.tmp/.complete"
    rm -rf "$dir" && mv "$dir.tmp" "$dir"
  fi
  "$BIN/segmap-dataset" extract --kitti "$dir" --sequences 00 --config configs/dataset/sim.yaml --out "$h5"
  rm -rf "$dir/sequences/00/velodyne" "$dir/sequences/00/labels"
}
town loops1 --config configs/sim/town-loops.yaml --set output.max_scans=2600
town loops3 --config configs/sim/town-loops.yaml --seed 3 --set output.max_scans=2600
town reverse5 --config configs/sim/town-reverse.yaml --seed 5 --set output.max_scans=2200
town test --config configs/sim/demo-test.yaml
[ -s "$OUT/data/train-towns.h5" ] || "$BIN/segmap-dataset" merge "$OUT/data/loops1.h5" "$OUT/data/loops3.h5" \
  "$OUT/data/reverse5.h5" --out "$OUT/data/train-towns.h5"

RUN="$OUT/runs/$NAME"
EVAL="$OUT/eval"
[ "$NAME" = segmap-long ] || EVAL="$OUT/eval-$NAME"
if [ ! -s "$RUN/model.pt" ]; then
  resume=()
  [ -f "$RUN/checkpoints/last" ] && resume=(--resume)
  "$BIN/segmap-train" --config "$CONFIG" --data "$OUT/data/train-towns.h5" --out "$RUN" "${EXTRA[@]}" "${resume[@]}"
fi
"$BIN/segmap-eval" --data "$OUT/data/test.h5" --model "$NAME=$RUN/model.pt" --baseline eigen \
  --set box_plot="$NAME",eigen --out "$EVAL"
cat "$EVAL/summary.md"
