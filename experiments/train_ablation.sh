#!/usr/bin/env bash
# The training-recipe ablation of docs/trainer.md: each variant of the SegMap recipe trained on the
# same data with the same seed and the same number of steps, then evaluated on the test drive with
# segmap-eval (ROC AUC, median k at completeness 90-100 %, reconstruction ratio), one table.
#
#   experiments/train_ablation.sh OUT TRAIN.h5 TEST.h5 [--only NAME,NAME] [--steps N] [--extra-train FILE.h5]
#                                [--threads N] [--list]
#
# TRAIN.h5 / TEST.h5: segmap-dataset files (scripts/demo.sh leaves the demo's in demo-out/data/).
# --steps N: training steps per variant (default 240, the demo's budget before this recipe: 4 x 60
# batches of 64). Every variant validates on the same 1000 seeded validation observations.
# --threads N: LibTorch threads of every training (default: the config's); 1 gives bit-identical results
# run to run, and is the faster choice when another job holds the other core.
# --extra-train: a larger train set (e.g. TRAIN.h5 merged with another town: segmap-dataset merge) for
# the variants that carry data=extra.
# A variant may carry steps_x=F: F x N steps (the same CPU time as a variant with a costlier step).
# Finished variants are reused (delete OUT/runs/NAME to redo one); a killed training resumes.
# Writes OUT/ablation.csv and OUT/ablation.md (the table, with each variant's settings), and
# OUT/runs/NAME, OUT/eval/NAME.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; }

# NAME | config file | --set overrides (space separated key=value). The segmap.yaml variants pin
# samples_per_class=4, the batch composition of segmap.yaml before the third ablation (now 2).
C="lr_schedule.type=cosine lr_schedule.warmup_steps=20"
# SegMini's sizes (configs/train/segmini.yaml) on the recipe of segmap.yaml.
MINI="model.architecture=segmini model.conv1_filters=16 model.conv2_filters=32 model.conv3_filters=32 model.fc_size=256 model.decoder_channels=16"
VARIANTS=(
  "a-paper|configs/train/segmap-paper.yaml|"
  "b-lr1e-3|configs/train/segmap-paper.yaml|learning_rate=1e-3"
  "c-lr1e-3-cosine|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C"
  "d-cosine-rec25|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25"
  "e-cosine-rec25-x2.5|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 steps_x=2.5"
  "f-lr3e-3-rec25|configs/train/segmap-paper.yaml|learning_rate=3e-3 $C loss.reconstruction_fraction=0.25"
  "g-rec25-smooth|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 loss.label_smoothing=0.1"
  "h-rec25-classes|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 sampler=classes samples_per_class=4"
  "i-rec25-triplet|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 sampler=classes samples_per_class=4 loss.triplet_weight=1"
  "j-rec25-clip|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 grad_clip_norm=5"
  "k-rec25-dropout0.2|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 model.dropout=0.2"
  "l-rec25-two-towns|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 data=extra"
  "m-rec25-bf16|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 bf16_autocast=true"
  "n-rec25-flip|configs/train/segmap-paper.yaml|learning_rate=1e-3 $C loss.reconstruction_fraction=0.25 augmentation.flip_probability=0.5"
  "y-recipe-class0.3|configs/train/segmap.yaml|loss.classification_weight=0.3 samples_per_class=4"
  "y-recipe-noclass|configs/train/segmap.yaml|loss.classification_weight=0 samples_per_class=4"
  "z-recipe|configs/train/segmap.yaml|samples_per_class=4"
  "u-recipe-margin1|configs/train/segmap.yaml|loss.triplet_margin=1.0 samples_per_class=4"
  "u-recipe-k8|configs/train/segmap.yaml|samples_per_class=8"
  "u-recipe-lr2e-3|configs/train/segmap.yaml|learning_rate=2e-3 samples_per_class=4"
  "u-recipe-rec50|configs/train/segmap.yaml|loss.reconstruction_fraction=0.5 samples_per_class=4"
  "u-recipe-x2|configs/train/segmap.yaml|steps_x=2 samples_per_class=4"
  "u-recipe-bf16|configs/train/segmap.yaml|bf16_autocast=true samples_per_class=4"
  "u-recipe-k2|configs/train/segmap.yaml|samples_per_class=2"
  "u-recipe-k8-margin1|configs/train/segmap.yaml|samples_per_class=8 loss.triplet_margin=1.0"
  "u-recipe-k8-noclass|configs/train/segmap.yaml|samples_per_class=8 loss.classification_weight=0"
  "z-recipe-x3.3|configs/train/segmap.yaml|steps_x=3.333333 samples_per_class=4"
  "v-k2-x1.5|configs/train/segmap.yaml|steps_x=1.5"
  "v-k2-x2|configs/train/segmap.yaml|steps_x=2"
  "v-k2-b128|configs/train/segmap.yaml|batch_size=128"
  "v-k2-bf16|configs/train/segmap.yaml|bf16_autocast=true"
  "v-k2-b128-x0.5|configs/train/segmap.yaml|batch_size=128 steps_x=0.5"
  "v-k2-b128-x0.75|configs/train/segmap.yaml|batch_size=128 steps_x=0.75"
  "v-k2-minc0|configs/train/segmap.yaml|data=extra"
  "w-k2-across|configs/train/segmap.yaml|class_pairing=across_tracks"
  "w-k2-across-minc0|configs/train/segmap.yaml|class_pairing=across_tracks data=extra"
  "x-k2-mem512|configs/train/segmap.yaml|loss.triplet_memory=512"
  "x-k2-mem2048|configs/train/segmap.yaml|loss.triplet_memory=2048"
  "x-k2-across-mem512|configs/train/segmap.yaml|class_pairing=across_tracks loss.triplet_memory=512"
  "x-k2-drop0.5|configs/train/segmap.yaml|augmentation.max_removed_fraction=0.5"
  "x-k2-occl0.8|configs/train/segmap.yaml|augmentation.max_occluded_fraction=0.8"
  "s-segmini|configs/train/segmap.yaml|$MINI"
  "s-segmini-x2|configs/train/segmap.yaml|$MINI steps_x=2"
  "s-segmini-x2-seed2|configs/train/segmap.yaml|$MINI steps_x=2 seed=2"
  "s-segmini-x3|configs/train/segmap.yaml|$MINI steps_x=3"
  "s-segmini-x2-seed3|configs/train/segmap.yaml|$MINI steps_x=2 seed=3"
  "s-segmini-x2-across-minc0|configs/train/segmap.yaml|$MINI steps_x=2 class_pairing=across_tracks data=extra"
  "u-recipe-k2-seed2|configs/train/segmap.yaml|seed=2"
)

[ $# -ge 1 ] || { usage; exit 2; }
case "$1" in -h|--help) usage; exit 0 ;; --list) printf '%s\n' "${VARIANTS[@]}"; exit 0 ;; esac
[ $# -ge 3 ] || { usage; exit 2; }
OUT=$1 TRAIN=$2 TEST=$3; shift 3
ONLY="" STEPS=240 EXTRA_TRAIN="" THREADS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --only) ONLY=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --extra-train) EXTRA_TRAIN=$2; shift 2 ;;
    --threads) THREADS=(--set threads="$2"); shift 2 ;;
    --list) printf '%s\n' "${VARIANTS[@]}"; exit 0 ;;
    *) echo "train_ablation: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done
BUILD_DIR=${SEGMAP_BUILD_DIR:-build}
case "$BUILD_DIR" in /*) BIN="$BUILD_DIR/bin" ;; *) BIN="$(pwd)/$BUILD_DIR/bin" ;; esac
for t in segmap-train segmap-eval; do
  [ -x "$BIN/$t" ] || { echo "train_ablation: $BIN/$t is missing (scripts/build.sh)" >&2; exit 1; }
done
for f in "$TRAIN" "$TEST"; do [ -s "$f" ] || { echo "train_ablation: $f: no such dataset file" >&2; exit 1; }; done
mkdir -p "$OUT/runs" "$OUT/eval"

for v in "${VARIANTS[@]}"; do
  IFS='|' read -r name config sets <<< "$v"
  if [ -n "$ONLY" ] && [[ ",$ONLY," != *",$name,"* ]]; then continue; fi
  run="$OUT/runs/$name"
  steps=$STEPS
  data=$TRAIN
  for s in $sets; do
    [ "$s" = data=extra ] || continue
    [ -s "$EXTRA_TRAIN" ] || { echo "train_ablation: $name needs --extra-train FILE.h5" >&2; exit 1; }
    data=$EXTRA_TRAIN
  done
  args=(--config "$config" --data "$data" --out "$run" --quiet --no-plot)
  for s in $sets; do
    case "$s" in
      data=extra) ;;
      steps_x=*) steps=$(/usr/bin/python3 -c "print(round($STEPS * ${s#steps_x=}))") ;;
      *) args+=(--set "$s") ;;
    esac
  done
  args+=(--set epochs=1 --set max_batches_per_epoch="$steps" --set max_val_samples=1000 --set semantic.epochs=0 "${THREADS[@]}")
  if [ ! -s "$run/model.pt" ]; then
    resume=()
    [ -f "$run/checkpoints/last" ] && resume=(--resume)
    echo "[train_ablation] $name: training ($STEPS steps)"
    t0=$SECONDS
    "$BIN/segmap-train" "${args[@]}" "${resume[@]}" > "$run.log" 2>&1 || { cat "$run.log" >&2; exit 1; }
    echo "$((SECONDS - t0))" > "$run/train_seconds"
  fi
  if [ ! -s "$OUT/eval/$name/auc.csv" ]; then
    echo "[train_ablation] $name: evaluating"
    "$BIN/segmap-eval" --data "$TEST" --model "$name=$run/model.pt" --set max_reconstructions=1000 \
      --out "$OUT/eval/$name" > "$OUT/eval/$name.log" 2>&1 || { cat "$OUT/eval/$name.log" >&2; exit 1; }
  fi
  printf '%s\n' "$sets" > "$run/ablation_sets"
  echo "$steps" > "$run/ablation_steps"
  echo "$config" > "$run/ablation_config"
done

/usr/bin/python3 - "$OUT" <<'EOF'
import csv, os, sys
out = sys.argv[1]
rows = []
for name in sorted(os.listdir(os.path.join(out, "runs"))):
    run = os.path.join(out, "runs", name)
    ev = os.path.join(out, "eval", name)
    if not os.path.isfile(os.path.join(ev, "auc.csv")):
        continue
    m = list(csv.DictReader(open(os.path.join(run, "metrics.csv"))))[-1]
    auc = next(csv.DictReader(open(os.path.join(ev, "auc.csv"))))["auc"]
    kn = [r for r in csv.DictReader(open(os.path.join(ev, "kneighbours.csv"))) if float(r["completeness_hi"]) > 0.95]
    rec = next(csv.DictReader(open(os.path.join(ev, "reconstruction.csv"))), {}).get("reconstruction_ratio", "nan")
    secs = open(os.path.join(run, "train_seconds")).read().strip() if os.path.exists(os.path.join(run, "train_seconds")) else ""
    sets = open(os.path.join(run, "ablation_sets")).read().strip()
    steps = open(os.path.join(run, "ablation_steps")).read().strip()
    cfg = open(os.path.join(run, "ablation_config")).read().strip()
    rows.append(dict(variant=name, config=cfg, sets=sets, steps=steps, train_seconds=secs,
                     val_accuracy=m["val_accuracy"], val_classification_loss=m["val_classification_loss"],
                     roc_auc=auc, median_k_complete=kn[0]["median"] if kn else "nan", reconstruction_ratio=rec))
keys = ["variant", "config", "sets", "steps", "train_seconds", "val_accuracy", "val_classification_loss",
        "roc_auc", "median_k_complete", "reconstruction_ratio"]
tmp = os.path.join(out, "ablation.csv.tmp")
with open(tmp, "w", newline="") as f:
    w = csv.DictWriter(f, keys); w.writeheader(); w.writerows(rows)
os.replace(tmp, os.path.join(out, "ablation.csv"))
f = lambda x, p: ("%." + str(p) + "f") % float(x) if x not in ("", "nan") else "-"
md = ["| variant | settings (over the config) | steps | train s | val acc | ROC AUC | median k, 90-100 % | reconstruction |",
      "| --- | --- | --- | --- | --- | --- | --- | --- |"]
for r in rows:
    md.append("| %s | `%s` %s | %s | %s | %s | %s | %s | %s |" % (r["variant"], os.path.basename(r["config"]), r["sets"],
              r["steps"], r["train_seconds"], f(r["val_accuracy"], 3), f(r["roc_auc"], 3), f(r["median_k_complete"], 1),
              f(r["reconstruction_ratio"], 3)))
tmp = os.path.join(out, "ablation.md.tmp")
open(tmp, "w").write("\n".join(md) + "\n")
os.replace(tmp, os.path.join(out, "ablation.md"))
print("\n".join(md))
EOF
