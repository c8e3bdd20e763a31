#!/usr/bin/env bash
# The README's first command: installs dependencies, builds, and runs the whole SegMap
# pipeline on simulated towns: simulate a train and a test drive, extract segment datasets,
# train the SegMap descriptor (SegMini at the CPU recipe) and its semantic head, evaluate it
# against the eigenvalue baseline, localize online with loop closures on the test drive, and
# write demo-out/report.md.
#
#   scripts/demo.sh [--out DIR] [--quick] [--force] [--kitti DIR] [--no-build]
#
# Stages are restartable: a rerun reuses every stage whose outputs are complete (each tool
# writes its files atomically; a stage is marked done only after its tool succeeded), unless
# --force. --quick runs a tiny version (a couple of minutes), used by the test suite.
# --kitti DIR runs the same on real KITTI (the folder of the official odometry download,
# holding sequences/ and poses/): train on 05,06, test on 00, as in the paper.
# When SEGMAP_KITTI_FIXTURES (and SEGMAP_KITTI_ODOMETRY) name the real KITTI extracts, the
# descriptor is also scored on their scan pairs (segmap-eval scan-pairs) and the report says how.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
OUT=demo-out
FORCE=0
QUICK=0
BUILD=1
KITTI=""
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --force) FORCE=1; shift ;;
    --quick) QUICK=1; shift ;;
    --kitti) KITTI=$2; shift 2 ;;
    --no-build) BUILD=0; shift ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "demo: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
BUILD_DIR=${SEGMAP_BUILD_DIR:-build}
case "$BUILD_DIR" in /*) BIN="$BUILD_DIR/bin" ;; *) BIN="$ROOT/$BUILD_DIR/bin" ;; esac
TIMES="$OUT/stage_times.csv"
[ "$FORCE" = 1 ] && rm -f "$OUT"/.done-* "$TIMES"
[ -f "$TIMES" ] || echo "stage,seconds" > "$TIMES"

N_STAGES=9
STAGE_NO=0
# run_stage NAME DESCRIPTION COMMAND...: runs unless already done; records its wall time.
run_stage() {
  local name=$1 what=$2; shift 2
  STAGE_NO=$((STAGE_NO + 1))
  echo
  echo "=== [demo ${STAGE_NO}/${N_STAGES}] ${what}"
  if [ "$FORCE" = 0 ] && [ -f "$OUT/.done-$name" ]; then
    echo "    done before: reusing its outputs (--force to redo)"
    return 0
  fi
  local t0=$SECONDS
  "$@"
  local dt=$((SECONDS - t0))
  grep -v "^$name," "$TIMES" > "$TIMES.tmp" || true
  echo "$name,$dt" >> "$TIMES.tmp" && mv "$TIMES.tmp" "$TIMES"
  touch "$OUT/.done-$name"
  echo "    ${name}: ${dt} s"
}

if [ "$QUICK" = 1 ]; then
  # Two different tiny towns (seeds 7 and 8); a short training schedule; the online run on the test town.
  SIM_TRAIN=(--config configs/sim/tiny.yaml --seed 7 --set sensor.azimuth_steps=1000)
  SIM_TEST=(--config configs/sim/tiny.yaml --seed 8 --set sensor.azimuth_steps=1000)
  TRAIN_SET=(--set epochs=2 --set max_batches_per_epoch=30 --set batch_size=16 --set max_val_samples=256
             --set lr_schedule.warmup_steps=10 --set semantic.epochs=20)
  EVAL_SET=(--set roc.negatives_per_positive=100 --set max_reconstructions=500)
  LOC_CONFIG=configs/localize/sim.yaml
  MAPQ_SET=(--set map_scans=400)
else
  SIM_TRAIN=(--config configs/sim/town-loops.yaml --set output.max_scans=2600)
  SIM_TEST=(--config configs/sim/demo-test.yaml)
  # 480 steps of SegMini at the CPU recipe (configs/train/segmini-recipe.yaml), less CPU time than SegMap's 240
  # steps of the same recipe and a better descriptor on the other town (docs/trainer.md, "Ablation",
  # the sixth).
  TRAIN_SET=(--set epochs=4 --set max_batches_per_epoch=120 --set max_val_samples=1000 --set semantic.epochs=30
             --set semantic.max_observations_per_segment=2)
  EVAL_SET=()
  MAPQ_SET=(--set map_scans=500)  # the first pass of demo-test.yaml
  LOC_CONFIG=configs/localize/sim.yaml
fi

# The descriptor CNN: SegMini (SegMap's architecture at half the filters) at the CPU recipe. The run stays in
# runs/segmap (the SegMap-family model the later stages and tools read by default).
TRAIN_CONFIG=configs/train/segmini-recipe.yaml

stage_build() {
  scripts/install-deps.sh
  scripts/build.sh
}

simulate() {  # simulate DIR args...
  local dir=$1; shift
  rm -rf "$dir.tmp"
  "$BIN/segmap-simulate" "$@" --out "$dir.tmp" --sequence 00
  rm -rf "$dir" && mv "$dir.tmp" "$dir"
}
stage_simulate() {
  simulate "$OUT/sim/train" "${SIM_TRAIN[@]}"
  simulate "$OUT/sim/test" "${SIM_TEST[@]}"
}

stage_extract() {
  mkdir -p "$OUT/data"
  if [ -n "$KITTI" ]; then
    "$BIN/segmap-dataset" extract --kitti "$KITTI" --sequences 05,06 --config configs/dataset/kitti.yaml --out "$OUT/data/train.h5"
    "$BIN/segmap-dataset" extract --kitti "$KITTI" --sequences 00 --config configs/dataset/kitti.yaml --out "$OUT/data/test.h5"
  else
    "$BIN/segmap-dataset" extract --kitti "$OUT/sim/train" --sequences 00 --config configs/dataset/sim.yaml --out "$OUT/data/train.h5"
    "$BIN/segmap-dataset" extract --kitti "$OUT/sim/test" --sequences 00 --config configs/dataset/sim.yaml --out "$OUT/data/test.h5"
    # The train drive's scans (2.3 MB each) are no longer needed: its segments are in train.h5.
    rm -rf "$OUT/sim/train/sequences/00/velodyne" "$OUT/sim/train/sequences/00/labels"
    rm -f "$OUT/.done-simulate"
  fi
}

stage_train() {
  local resume=()
  [ -f "$OUT/runs/segmap/checkpoints/last" ] && resume=(--resume)
  "$BIN/segmap-train" --config "$TRAIN_CONFIG" --data "$OUT/data/train.h5" --out "$OUT/runs/segmap" \
    "${TRAIN_SET[@]}" "${resume[@]}"
}

stage_eval() {
  "$BIN/segmap-eval" --data "$OUT/data/test.h5" --model "segmap=$OUT/runs/segmap/model.pt" --baseline eigen \
    --set box_plot=segmap,eigen "${EVAL_SET[@]}" --out "$OUT/eval"
}

# Real scans: the descriptor on the scan pairs of the real KITTI extracts (configs/eval/pairs-*.txt).
real_pairs_args() {
  REAL_PAIRS=()
  [ -n "${SEGMAP_KITTI_FIXTURES:-}" ] && [ -d "$SEGMAP_KITTI_FIXTURES/sequences" ] &&
    REAL_PAIRS+=(--kitti "$SEGMAP_KITTI_FIXTURES" --pairs configs/eval/pairs-kitti-fixtures.txt)
  [ -n "${SEGMAP_KITTI_ODOMETRY:-}" ] && [ -d "$SEGMAP_KITTI_ODOMETRY/sequences" ] &&
    REAL_PAIRS+=(--kitti "$SEGMAP_KITTI_ODOMETRY" --pairs configs/eval/pairs-kitti-odometry.txt)
  return 0
}
stage_eval_real() {
  "$BIN/segmap-eval" scan-pairs "${REAL_PAIRS[@]}" --model "segmap=$OUT/runs/segmap/model.pt" --baseline eigen \
    --out "$OUT/eval-real"
}

stage_localize() {
  local kitti_dir="$OUT/sim/test" seq=00
  [ -n "$KITTI" ] && kitti_dir=$KITTI
  "$BIN/segmap-localize" --kitti "$kitti_dir" --sequence "$seq" --model "$OUT/runs/segmap/model.pt" \
    --config "$LOC_CONFIG" --mode online --odometry lidar --out "$OUT/loc"
}

stage_localize_map_query() {  # global localization: map from the first scans, queries from the rest
  local kitti_dir="$OUT/sim/test" seq=00 set=("${MAPQ_SET[@]}")
  [ -n "$KITTI" ] && kitti_dir=$KITTI && set=(--set map_scans=3000)
  "$BIN/segmap-localize" --kitti "$kitti_dir" --sequence "$seq" --model "$OUT/runs/segmap/model.pt" \
    --config "$LOC_CONFIG" --mode map-query "${set[@]}" --out "$OUT/locq"
}

stage_report() {
  /usr/bin/python3 experiments/demo_report.py "$OUT"
}

if [ "$BUILD" = 1 ]; then
  STAGE_NO=$((STAGE_NO + 1)); echo "=== [demo 1/${N_STAGES}] dependencies and build"; stage_build
else
  STAGE_NO=$((STAGE_NO + 1))
fi
for tool in segmap-simulate segmap-dataset segmap-train segmap-eval segmap-localize; do
  [ -x "$BIN/$tool" ] || { echo "demo: $BIN/$tool is missing: the build did not produce it" >&2; exit 1; }
done
if [ -z "$KITTI" ]; then
  [ -f "$OUT/.done-extract" ] && [ "$FORCE" = 0 ] && touch "$OUT/.done-simulate"  # train scans were cleaned up
run_stage simulate "simulate a train town drive and a test town drive with revisits" stage_simulate
else
  STAGE_NO=$((STAGE_NO + 1)); echo "=== [demo 2/${N_STAGES}] real KITTI at $KITTI: nothing to simulate"
fi
run_stage extract "extract segments and ground-truth correspondences (HDF5)" stage_extract
run_stage train "train the SegMap descriptor (SegMini, 480 steps) and its semantic head" stage_train
run_stage eval "evaluate SegMap against the eigenvalue baseline (ROC, k-neighbours)" stage_eval
real_pairs_args
if [ ${#REAL_PAIRS[@]} -gt 0 ]; then
  run_stage eval_real "score SegMap and the eigenvalue baseline on real KITTI scan pairs" stage_eval_real
else
  STAGE_NO=$((STAGE_NO + 1)); rm -f "$OUT/.done-eval_real"
  echo; echo "=== [demo ${STAGE_NO}/${N_STAGES}] real KITTI scan pairs: skipped (set SEGMAP_KITTI_FIXTURES to the real extracts)"
fi
run_stage localize "online loop closure with pose-graph correction on the test drive" stage_localize
run_stage localize_map_query "global localization on the test drive (map from its first scans, queries from the rest)" stage_localize_map_query
run_stage report "write the report" stage_report
STAGE_NO=$((STAGE_NO + 1))
echo
echo "[demo] done: open $OUT/report.md"
if [ -f "$OUT/loc/viewer/index.html" ]; then
  echo "[demo] the map in 3D, offline in a browser: $OUT/loc/viewer/index.html"
fi
