#!/usr/bin/env bash
# The paper's descriptor comparison end to end (IJRR 2019, Section 5): trains SegMap, SegMini,
# classification-only, autoencoder-only and triplet (batch-hard) descriptors, SegMap with
# descriptor sizes 16, 32, 64 and 128, evaluates all of them and the eigenvalue baseline on the
# test drive (ROC, k-neighbours versus completeness, reconstruction, semantics), and writes
# OUT/eval/summary.md and OUT/reconstruction_by_size.csv.
#
#   experiments/paper_descriptors.sh TRAIN.h5 TEST.h5 OUT [--set key=value ...]
#
# TRAIN.h5 / TEST.h5: segmap-dataset extract outputs (scripts/demo.sh leaves them in
# demo-out/data/). Extra --set arguments go to every segmap-train run, e.g.
#   --set epochs=1 --set max_batches_per_epoch=5      (a smoke test: a minute or two)
# Default schedule: EPOCHS (env, default 4) epochs of every variant, about 4-5 minutes each on
# 2 cores for a tiny-town dataset. Finished runs are reused (delete OUT/runs/NAME to redo one);
# a killed training resumes from its last checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 3 ]; then sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 2; fi
TRAIN=$1 TEST=$2 OUT=$3
shift 3
EXTRA=("$@")
BUILD_DIR=${SEGMAP_BUILD_DIR:-build}
case "$BUILD_DIR" in /*) BIN="$BUILD_DIR/bin" ;; *) BIN="$(pwd)/$BUILD_DIR/bin" ;; esac
EPOCHS=${EPOCHS:-4}
for f in "$TRAIN" "$TEST"; do [ -f "$f" ] || { echo "paper_descriptors: $f not found" >&2; exit 1; }; done
for t in segmap-train segmap-eval; do
  [ -x "$BIN/$t" ] || { echo "paper_descriptors: $BIN/$t is missing (scripts/build.sh)" >&2; exit 1; }
done
mkdir -p "$OUT/runs"

train() {  # train NAME CONFIG [--set ...]
  local name=$1 config=$2; shift 2
  local dir="$OUT/runs/$name"
  if [ -s "$dir/model.pt" ]; then echo "[paper_descriptors] $name: done before"; return 0; fi
  local resume=()
  [ -f "$dir/checkpoints/last" ] && resume=(--resume)
  echo "[paper_descriptors] training $name ($config)"
  "$BIN/segmap-train" --config "$config" --data "$TRAIN" --out "$dir" --set epochs="$EPOCHS" \
    "$@" "${EXTRA[@]}" "${resume[@]}"
}

train segmap configs/train/segmap.yaml --set semantic.epochs=60
train segmini configs/train/segmini.yaml
train classification configs/train/classification.yaml
train autoencoder configs/train/autoencoder.yaml
train triplet configs/train/triplet.yaml
for size in 16 32 128; do  # 64 is the segmap run
  train "segmap-d$size" configs/train/segmap.yaml --set model.descriptor_size=$size
done

models=()
for name in segmap segmini classification autoencoder triplet segmap-d16 segmap-d32 segmap-d128; do
  models+=(--model "$name=$OUT/runs/$name/model.pt")
done
"$BIN/segmap-eval" --data "$TEST" "${models[@]}" --baseline eigen --set box_plot=segmap,segmini,eigen \
  --out "$OUT/eval"

# Reconstruction quality by descriptor size (paper Table: reconstruction versus descriptor size).
{
  echo "descriptor_size,model,reconstruction_ratio"
  for name in segmap-d16 segmap-d32 segmap segmap-d128; do
    awk -F, -v n="$name" 'NR > 1 && $1 == n {print $2 "," $1 "," $3}' "$OUT/eval/reconstruction.csv"
  done
} > "$OUT/reconstruction_by_size.csv.tmp" && mv "$OUT/reconstruction_by_size.csv.tmp" "$OUT/reconstruction_by_size.csv"
echo "[paper_descriptors] done: $OUT/eval/summary.md, $OUT/reconstruction_by_size.csv"
