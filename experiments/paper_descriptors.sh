#!/usr/bin/env bash
# The paper's descriptor comparison end to end (IJRR 2019, Section 5): simulates a train and a
# test town (or uses given datasets, or real KITTI), trains SegMap, SegMini, classification-only,
# autoencoder-only and triplet (batch-hard) descriptors, SegMap and the autoencoder with
# descriptor sizes 16, 32, 64 and 128, evaluates all of them and the eigenvalue baseline on the
# test drive (ROC, k-neighbours versus completeness, reconstruction, semantics), and writes
# OUT/README.md (what each figure shows, against the paper), OUT/eval/* and
# OUT/reconstruction_by_size.csv.
#
#   experiments/paper_descriptors.sh OUT [--data TRAIN.h5 TEST.h5 | --full KITTI_DIR] [--set key=value ...]
#
# Default: the demo's drives (town-loops 2600 scans to train, demo-test 1804 to test), simulated
# and extracted into OUT/sim and OUT/data. --data: existing segmap-dataset files (scripts/demo.sh
# leaves them in demo-out/data/). --full KITTI_DIR: the paper's split of the official KITTI odometry
# download (sequences 05 and 06 to train, 00 to test; velodyne + poses); use EPOCHS=30 for the
# paper's schedule (days on 2 cores: a GPU machine is the place for it).
# Extra --set arguments go to every segmap-train run, e.g.
#   --set epochs=1 --set max_batches_per_epoch=5      (a smoke test: a minute or two per model)
# Default schedule: EPOCHS (env, default 4) epochs of at most 60 batches of 64, a 1000-sample
# validation subset: about 5 minutes per model on an idle 2-core machine. Finished runs are
# reused (delete OUT/runs/NAME to redo one); a killed training resumes from its last checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//'; }
[ $# -ge 1 ] || { usage; exit 2; }
case "$1" in -h|--help) usage; exit 0 ;; esac
OUT=$1; shift
TRAIN="" TEST="" KITTI=""
EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --data) [ $# -ge 3 ] || { echo "paper_descriptors: --data needs TRAIN.h5 TEST.h5" >&2; exit 2; }
            TRAIN=$2 TEST=$3; shift 3 ;;
    --full) [ $# -ge 2 ] || { echo "paper_descriptors: --full needs the KITTI folder" >&2; exit 2; }
            KITTI=$2; shift 2 ;;
    --set) [ $# -ge 2 ] || { echo "paper_descriptors: --set needs key=value" >&2; exit 2; }
           EXTRA+=(--set "$2"); shift 2 ;;
    *) echo "paper_descriptors: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done
BUILD_DIR=${SEGMAP_BUILD_DIR:-build}
case "$BUILD_DIR" in /*) BIN="$BUILD_DIR/bin" ;; *) BIN="$(pwd)/$BUILD_DIR/bin" ;; esac
EPOCHS=${EPOCHS:-4}
for t in segmap-simulate segmap-dataset segmap-train segmap-eval; do
  [ -x "$BIN/$t" ] || { echo "paper_descriptors: $BIN/$t is missing (scripts/build.sh)" >&2; exit 1; }
done
mkdir -p "$OUT/data"

extract() {  # extract OUT.h5 segmap-dataset-args...: skipped when the file exists (written atomically)
  local out=$1; shift
  if [ -s "$out" ]; then echo "[paper_descriptors] $out: done before"; return 0; fi
  "$BIN/segmap-dataset" extract "$@" --out "$out"
}
simulate() {  # simulate DIR args...
  local dir=$1; shift
  if [ -f "$dir/.complete" ]; then return 0; fi
  rm -rf "$dir.tmp"
  "$BIN/segmap-simulate" "$@" --out "$dir.tmp" --sequence 00
  touch "$dir.tmp/.complete"
  rm -rf "$dir" && mv "$dir.tmp" "$dir"
}
if [ -n "$TRAIN" ]; then
  SOURCE="datasets $TRAIN (train) and $TEST (test)"
elif [ -n "$KITTI" ]; then
  extract "$OUT/data/train.h5" --kitti "$KITTI" --sequences 05,06 --config configs/dataset/kitti.yaml
  extract "$OUT/data/test.h5" --kitti "$KITTI" --sequences 00 --config configs/dataset/kitti.yaml
  TRAIN=$OUT/data/train.h5 TEST=$OUT/data/test.h5
  SOURCE="KITTI odometry at $KITTI: sequences 05 and 06 (train), 00 (test), as in the paper"
else
  [ -s "$OUT/data/train.h5" ] || simulate "$OUT/sim/train" --config configs/sim/town-loops.yaml --set output.max_scans=2600
  [ -s "$OUT/data/test.h5" ] || simulate "$OUT/sim/test" --config configs/sim/demo-test.yaml
  extract "$OUT/data/train.h5" --kitti "$OUT/sim/train" --sequences 00 --config configs/dataset/sim.yaml
  extract "$OUT/data/test.h5" --kitti "$OUT/sim/test" --sequences 00 --config configs/dataset/sim.yaml
  rm -rf "$OUT/sim"  # 2.3 MB per scan; the segments are in the datasets
  TRAIN=$OUT/data/train.h5 TEST=$OUT/data/test.h5
  SOURCE="simulated towns (configs/sim/town-loops.yaml, 2600 scans, to train; configs/sim/demo-test.yaml, 1804 scans, to test)"
fi
for f in "$TRAIN" "$TEST"; do [ -f "$f" ] || { echo "paper_descriptors: $f not found" >&2; exit 1; }; done
SCHEDULE="$EPOCHS epochs of at most 60 batches of 64, 1000 validation samples${EXTRA[*]:+, }${EXTRA[*]}"
mkdir -p "$OUT/runs"

train() {  # train NAME CONFIG [--set ...]
  local name=$1 config=$2; shift 2
  local dir="$OUT/runs/$name"
  if [ -s "$dir/model.pt" ]; then echo "[paper_descriptors] $name: done before"; return 0; fi
  local resume=()
  [ -f "$dir/checkpoints/last" ] && resume=(--resume)
  echo "[paper_descriptors] training $name ($config)"
  "$BIN/segmap-train" --config "$config" --data "$TRAIN" --out "$dir" --set epochs="$EPOCHS" \
    --set max_batches_per_epoch=60 --set max_val_samples=1000 "$@" "${EXTRA[@]}" "${resume[@]}"
}

# The paper's recipe for every variant (configs/train/segmap.yaml is the CPU recipe of docs/trainer.md).
train segmap configs/train/segmap-paper.yaml --set semantic.epochs=60
train segmini configs/train/segmini.yaml
train classification configs/train/classification.yaml
train autoencoder configs/train/autoencoder.yaml
train triplet configs/train/triplet.yaml
for size in 16 32 128; do  # 64 is the segmap run
  train "segmap-d$size" configs/train/segmap-paper.yaml --set model.descriptor_size=$size
done
for size in 16 32 128; do  # the paper's reconstruction table compares SegMap and the autoencoder by size
  train "autoencoder-d$size" configs/train/autoencoder.yaml --set model.descriptor_size=$size
done

models=()
for name in segmap segmini classification autoencoder triplet segmap-d16 segmap-d32 segmap-d128 \
            autoencoder-d16 autoencoder-d32 autoencoder-d128; do
  models+=(--model "$name=$OUT/runs/$name/model.pt")
done
"$BIN/segmap-eval" --data "$TEST" "${models[@]}" --baseline eigen --set box_plot=segmap,segmini,eigen \
  --out "$OUT/eval"

# Reconstruction quality by descriptor size (the paper's table "tbl:stats_ae": SegMap 0.86/0.89/0.91/0.92 against the
# autoencoder 0.87/0.91/0.93/0.94 for 16/32/64/128 values).
awk -F, 'NR == FNR { if (FNR > 1) r[$1] = $3; next }
  FNR == 1 { print "descriptor_size,segmap,autoencoder"; next }
  { print $1 "," (($2 in r) ? r[$2] : "") "," (($3 in r) ? r[$3] : "") }' \
  "$OUT/eval/reconstruction.csv" - > "$OUT/reconstruction_by_size.csv.tmp" <<'SIZES'
size,segmap,autoencoder
16,segmap-d16,autoencoder-d16
32,segmap-d32,autoencoder-d32
64,segmap,autoencoder
128,segmap-d128,autoencoder-d128
SIZES
mv "$OUT/reconstruction_by_size.csv.tmp" "$OUT/reconstruction_by_size.csv"
{
  cat <<README
# The paper's descriptor comparison, reproduced

Made by \`experiments/paper_descriptors.sh $OUT\` on $(date -u +%Y-%m-%d) from $SOURCE.
Training schedule of every model: $SCHEDULE (the paper trained for far longer, on KITTI).

## Figures (in \`eval/\`, each with its CSV)

- \`roc.png\` (\`roc.csv\`, \`auc.csv\`): ROC of every descriptor: positives are pairs of observations of
  corresponding segments from different visits, negatives pairs whose centroids are more than 20 m apart;
  the score is the L2 distance. The paper's Figure "fig:roc": triplet best, SegMap close, the
  eigenvalue baseline clearly below, the autoencoder lowest of the CNNs.
- \`kneighbours.png\` (\`kneighbours.csv\`): median number of neighbours needed to retrieve the right
  complete segment, against completeness (observation size / final size), log axis. The paper's
  "subfig:neighbours-lines": SegMap best for complete segments, the autoencoder worst for partial ones.
- \`kneighbours_box.png\`: the same as box plots for SegMap, SegMini and the eigenvalue baseline
  ("subfig:neighbours-box").
- \`reconstruction.csv\`, and \`reconstruction_by_size.csv\` here: ratio of points with a counterpart within
  one voxel between a segment and its decoding, by descriptor size, SegMap against the autoencoder
  (paper "tbl:stats_ae": SegMap 0.86 / 0.89 / 0.91 / 0.92, autoencoder 0.87 / 0.91 / 0.93 / 0.94 at 16 / 32 / 64 / 128).
- \`semantics.csv\`: accuracy and confusion matrix of SegMap's semantic head (paper: 89 % train, 85 % test).

## Summary

README
  cat "$OUT/eval/summary.md" | sed '1,/^$/d'
  echo
  echo "## Reconstruction by descriptor size"
  echo
  echo "| descriptor size | SegMap | autoencoder | paper SegMap | paper autoencoder |"
  echo "| --- | --- | --- | --- | --- |"
  awk -F, 'BEGIN { ps[16] = "0.86"; ps[32] = "0.89"; ps[64] = "0.91"; ps[128] = "0.92";
                   pa[16] = "0.87"; pa[32] = "0.91"; pa[64] = "0.93"; pa[128] = "0.94" }
    NR > 1 { printf "| %s | %s | %s | %s | %s |\n", $1, $2, $3, ps[$1], pa[$1] }' "$OUT/reconstruction_by_size.csv"
} > "$OUT/README.md.tmp" && mv "$OUT/README.md.tmp" "$OUT/README.md"
echo "[paper_descriptors] done: $OUT/README.md, $OUT/eval/summary.md, $OUT/reconstruction_by_size.csv"
