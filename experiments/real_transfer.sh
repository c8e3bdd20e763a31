#!/usr/bin/env bash
# Does the descriptor transfer to real scans? Each variant (training data, config, augmentations) is
# trained with the demo's budget and scored side by side on the simulated test drive (segmap-eval:
# ROC AUC, median k at completeness 90-100 % and 40-50 %), on the same drive's single-scan pairs
# (configs/eval/pairs-demo-test.txt: the real pairs' protocol on simulated scans) and on the real KITTI
# fixture scan pairs (segmap-eval scan-pairs: top-1, top-5, median rank), with the eigenvalue baseline
# as the floor.
#
#   experiments/real_transfer.sh OUT [--only NAME,NAME] [--list]
#
# Needs the demo's datasets (scripts/demo.sh leaves demo-out/data/{train,test}.h5; DEMO=DIR for
# another demo folder) and SEGMAP_KITTI_FIXTURES (and SEGMAP_KITTI_ODOMETRY when set) for the real
# pairs. A variant may name its own training file (data=PATH). Finished variants are reused (delete
# OUT/runs/NAME to redo one). Writes OUT/ablation.csv and OUT/ablation.md.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }
BIN=${SEGMAP_BUILD_DIR:-build}/bin
DEMO=${DEMO:-demo-out}
# Where the variants' own training files are (data=$RT_DATA/NAME.h5; experiments/real_transfer_data.sh makes them).
RT_DATA=${RT_DATA:-$DEMO/data}
OUT=""
ONLY=""
LIST=0
while [ $# -gt 0 ]; do
  case "$1" in
    --only) ONLY=$2; shift 2 ;;
    --list) LIST=1; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "real_transfer: unknown option '$1'" >&2; exit 2 ;;
    *) OUT=$1; shift ;;
  esac
done

# The demo's training budget (scripts/demo.sh): 4 x 120 batches of SegMini at the CPU recipe; no semantic head
# (it is trained after the descriptor and does not change it).
BUDGET="epochs=4 max_batches_per_epoch=120 max_val_samples=1000 semantic.epochs=0"
# NAME | config | --set overrides (key=value, space separated; data=PATH: another training file). The
# descriptor layer is linear by default; the variants with model.descriptor_relu=true are the ReLU layer
# of the original SegMap, as the demo trained it before.
VARIANTS=(
  "demo|configs/train/segmini-recipe.yaml|model.descriptor_relu=true"
  "demo-seed2|configs/train/segmini-recipe.yaml|model.descriptor_relu=true seed=2"
  "ground|configs/train/segmini-recipe.yaml|model.descriptor_relu=true augmentation.ground_remnant_probability=0.5"
  "jitter|configs/train/segmini-recipe.yaml|model.descriptor_relu=true augmentation.jitter_sigma_m=0.02"
  "holes|configs/train/segmini-recipe.yaml|model.descriptor_relu=true augmentation.max_holes=3"
  "scanlines|configs/train/segmini-recipe.yaml|model.descriptor_relu=true augmentation.scanline_probability=0.5 augmentation.min_scanline_range_m=15"
  "resample|configs/train/segmini-recipe.yaml|model.descriptor_relu=true augmentation.resample_probability=0.5 augmentation.max_resample_voxel_m=0.25"
  "occlusion0.8|configs/train/segmini-recipe.yaml|model.descriptor_relu=true augmentation.max_occluded_fraction=0.8"
  "real|configs/train/segmini-real.yaml|model.descriptor_relu=true"
  "veg|configs/train/segmini-recipe.yaml|model.descriptor_relu=true data=$RT_DATA/veg.h5"
  "multi|configs/train/segmini-recipe.yaml|model.descriptor_relu=true data=$RT_DATA/multi.h5"
  "segmap-arch|configs/train/segmap.yaml|model.descriptor_relu=true max_batches_per_epoch=60"
  "visibility|configs/train/segmini-recipe.yaml|model.descriptor_relu=true augmentation.visibility_probability=0.5"
  "visibility1|configs/train/segmini-recipe.yaml|model.descriptor_relu=true augmentation.visibility_probability=1"
  "linear|configs/train/segmini-recipe.yaml|model.descriptor_relu=false"
  "unit|configs/train/segmini-recipe.yaml|model.descriptor_relu=true model.normalize_descriptor=true"
  "linear-unit|configs/train/segmini-recipe.yaml|model.descriptor_relu=false model.normalize_descriptor=true"
  "linear-seed2|configs/train/segmini-recipe.yaml|model.descriptor_relu=false seed=2"
)
if [ "$LIST" = 1 ]; then printf '%s\n' "${VARIANTS[@]}" | cut -d'|' -f1; exit 0; fi
[ -n "$OUT" ] || { usage >&2; exit 2; }
[ -n "${SEGMAP_KITTI_FIXTURES:-}" ] || { echo "real_transfer: set SEGMAP_KITTI_FIXTURES (../shared/kitti)" >&2; exit 2; }
for f in "$DEMO/data/train.h5" "$DEMO/data/test.h5" "$DEMO/sim/test/poses/00.txt"; do
  [ -f "$f" ] || { echo "real_transfer: $f is missing: run scripts/demo.sh first (or DEMO=DIR)" >&2; exit 2; }
done
mkdir -p "$OUT/runs" "$OUT/eval" "$OUT/real" "$OUT/simpairs"
PAIRS=(--kitti "$SEGMAP_KITTI_FIXTURES" --pairs configs/eval/pairs-kitti-fixtures.txt)
if [ -n "${SEGMAP_KITTI_ODOMETRY:-}" ]; then
  PAIRS+=(--kitti "$SEGMAP_KITTI_ODOMETRY" --pairs configs/eval/pairs-kitti-odometry.txt)
fi

# field FILE ROW_PREFIX COLUMN: a column of the first CSV row that starts with ROW_PREFIX.
field() { awk -F, -v p="$2" -v c="$3" 'index($0, p) == 1 { print $c; exit }' "$1"; }

CSV=$OUT/ablation.csv
echo "variant,config,sets,train_seconds,sim_roc_auc,sim_median_k_complete,sim_median_k_40_50,sim_pairs_top1,real_queries,real_top1,real_top5,real_median_rank" > "$CSV.tmp.$$"
for v in "${VARIANTS[@]}"; do
  IFS='|' read -r name config sets <<< "$v"
  if [ -n "$ONLY" ] && [[ ",$ONLY," != *",$name,"* ]]; then continue; fi
  train=$DEMO/data/train.h5
  args=()
  for kv in $BUDGET $sets; do
    case "$kv" in data=*) train=${kv#data=} ;; *) args+=(--set "$kv") ;; esac
  done
  run=$OUT/runs/$name
  if [ ! -f "$run/model.pt" ] || [ ! -f "$run/.done" ]; then
    resume=()
    [ -f "$run/checkpoints/last" ] && resume=(--resume)
    t0=$SECONDS
    "$BIN/segmap-train" --config "$config" --data "$train" --out "$run" "${args[@]}" "${resume[@]}" --no-plot
    echo $((SECONDS - t0)) > "$run/.done"
  fi
  if [ ! -f "$OUT/eval/$name/summary.md" ]; then
    "$BIN/segmap-eval" --data "$DEMO/data/test.h5" --model "$name=$run/model.pt" --out "$OUT/eval/$name" > /dev/null
  fi
  if [ ! -f "$OUT/real/$name/scan_pairs_overall.csv" ]; then
    "$BIN/segmap-eval" scan-pairs "${PAIRS[@]}" --model "$name=$run/model.pt" --baseline eigen \
      --out "$OUT/real/$name" > /dev/null
  fi
  if [ ! -f "$OUT/simpairs/$name/scan_pairs_overall.csv" ]; then
    "$BIN/segmap-eval" scan-pairs --kitti "$DEMO/sim/test" --pairs configs/eval/pairs-demo-test.txt \
      --model "$name=$run/model.pt" --baseline eigen --out "$OUT/simpairs/$name" > /dev/null
  fi
  auc=$(field "$OUT/eval/$name/auc.csv" "$name," 2)
  kc=$(awk -F, -v n="$name" '$1 == n && $2 == "0.900" { print $5 }' "$OUT/eval/$name/kneighbours.csv")
  kp=$(awk -F, -v n="$name" '$1 == n && $2 == "0.400" { print $5 }' "$OUT/eval/$name/kneighbours.csv")
  o=$OUT/real/$name/scan_pairs_overall.csv
  sp=$(field "$OUT/simpairs/$name/scan_pairs_overall.csv" "$name,all," 5)
  echo "$name,$config,$sets,$(cat "$run/.done"),$auc,$kc,$kp,$sp,$(field "$o" "$name,all," 3),$(field "$o" "$name,all," 5),$(field "$o" "$name,all," 6),$(field "$o" "$name,all," 4)" >> "$CSV.tmp.$$"
  echo "real_transfer: $name done" >&2
done
# The eigenvalue baseline's row, from any variant's real-pair run.
o=$(ls "$OUT"/real/*/scan_pairs_overall.csv 2>/dev/null | head -1)
so=$(ls "$OUT"/simpairs/*/scan_pairs_overall.csv 2>/dev/null | head -1)
[ -n "$o" ] && echo "eigen,,,0,,,,$([ -n "$so" ] && field "$so" "eigen,all," 5),$(field "$o" "eigen,all," 3),$(field "$o" "eigen,all," 5),$(field "$o" "eigen,all," 6),$(field "$o" "eigen,all," 4)" >> "$CSV.tmp.$$"
mv "$CSV.tmp.$$" "$CSV"
{
  echo "| variant | settings | sim ROC AUC | sim median k 90-100 % | sim median k 40-50 % | sim scan pairs top-1 | real queries | real top-1 | real top-5 | real median rank |"
  echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
  tail -n +2 "$CSV" | awk -F, '{ printf "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, ($3 == "" ? "-" : $3), $5, $6, $7, $8, $9, $10, $11, $12 }'
} > "$OUT/ablation.md.tmp.$$"
mv "$OUT/ablation.md.tmp.$$" "$OUT/ablation.md"
cat "$OUT/ablation.md"
