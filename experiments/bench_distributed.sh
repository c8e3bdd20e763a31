#!/usr/bin/env bash
# Benchmark of data-parallel segmap-train on this machine: global samples/s of
# 1 rank x 2 threads, 2 ranks x 1 thread (with and without distributed.overlap) and 2 ranks x 2
# threads at the same global batch, side by side in one run, with each distributed row's all-reduce time and gradient bytes per step, and a
# scaling estimate for 2, 8 and 32 machines on 1 and 10 GbE (ring all-reduce, no overlap).
#
#   experiments/bench_distributed.sh DATA.h5 [--out DIR] [--config FILE] [--steps N] [--batch N]
#                                            [--set key=value ...]
#
# DATA.h5: any segment dataset, e.g. the demo's data/train.h5, or a small one in about a minute:
#   build/bin/segmap-simulate --config configs/sim/tiny.yaml --seed 7 --set sensor.azimuth_steps=1000 \
#       --out SIM --sequence 00
#   build/bin/segmap-dataset extract --kitti SIM --sequences 00 --config configs/dataset/sim.yaml --out DATA.h5
# Defaults: configs/train/segmap.yaml, 20 steps of a global batch of 64 (--batch), one epoch, 64
# validation samples. samples/s is metrics.csv's samples_per_second (training only, first step included).
# Run it on an otherwise idle machine: on a loaded one the rows compete with other processes.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; }
[ $# -ge 1 ] || { usage; exit 2; }
case "$1" in -h|--help) usage; exit 0 ;; esac
DATA=$1; shift
OUT=$(mktemp -d /tmp/bench-distributed.XXXXXX)
CONFIG=configs/train/segmap.yaml
STEPS=20
BATCH=64
EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT=$2; shift 2 ;;
    --config) CONFIG=$2; shift 2 ;;
    --steps) STEPS=$2; shift 2 ;;
    --batch) BATCH=$2; shift 2 ;;
    --set) EXTRA+=(--set "$2"); shift 2 ;;
    *) echo "bench_distributed: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done
BIN=${SEGMAP_BUILD_DIR:-build}/bin
mkdir -p "$OUT"
COMMON=(--config "$CONFIG" --data "$DATA" --epochs 1 --set max_batches_per_epoch="$STEPS" --set max_val_samples=64
        --set semantic.epochs=0 --no-plot --quiet "${EXTRA[@]}")

run() {  # run NAME ARGS...: one configuration; prints "samples/s allreduce_ms megabytes"
  local name=$1; shift
  rm -rf "$OUT/$name"
  "$BIN/segmap-train" "${COMMON[@]}" --out "$OUT/$name" "$@" > "$OUT/$name.log" 2>&1 ||
    { echo "bench_distributed: $name failed, see $OUT/$name.log" >&2; tail -3 "$OUT/$name.log" >&2; exit 1; }
  local sps ar
  sps=$(awk -F, 'NR == 2 { print $13 }' "$OUT/$name/metrics.csv")
  ar=$(sed -n 's/.*all-reduce: \([0-9.]*\) ms per step[^,]*, \([0-9.]*\) MB.*/\1 \2/p' "$OUT/$name.log" | tail -1)
  echo "$sps ${ar:--  -}"
}

echo "bench_distributed: $STEPS steps of a global batch of $BATCH, $CONFIG, $DATA ($(date -u +%FT%TZ), load $(cut -d' ' -f1-3 /proc/loadavg))"
read -r s12 _ _ <<< "$(run 1x2 --threads 2 --batch-size "$BATCH")"
read -r s21 a21 b21 <<< "$(run 2x1 --nproc 2 --threads 1 --batch-size $((BATCH / 2)))"
read -r s21f a21f b21f <<< "$(run 2x1-flat --nproc 2 --threads 1 --batch-size $((BATCH / 2)) --set distributed.overlap=false)"
read -r s22 a22 b22 <<< "$(run 2x2 --nproc 2 --threads 2 --batch-size $((BATCH / 2)))"

echo
echo "(all-reduce ms: wall time in the all-reduce calls, with overlap only what is left after the backward pass)"
echo "| ranks x LibTorch threads | global samples/s | vs 1 x 2 | all-reduce ms per step | gradient MB per step |"
echo "| --- | --- | --- | --- | --- |"
awk -v s12="$s12" -v s21="$s21" -v a21="$a21" -v b21="$b21" -v s22="$s22" -v a22="$a22" -v b22="$b22" \
    -v s21f="$s21f" -v a21f="$a21f" -v b21f="$b21f" 'BEGIN {
  printf "| 1 x 2 | %.1f | 100 %% | - | - |\n", s12
  printf "| 2 x 1 | %.1f | %.0f %% | %s | %s |\n", s21, 100 * s21 / s12, a21, b21
  printf "| 2 x 1, overlap off | %.1f | %.0f %% | %s | %s |\n", s21f, 100 * s21f / s12, a21f, b21f
  printf "| 2 x 2 | %.1f | %.0f %% | %s | %s |\n", s22, 100 * s22 / s12, a22, b22
}'

# Scaling estimate: one rank per machine computing a step of BATCH samples as fast as 1 x 2 here
# (t = BATCH / s12), then a ring all-reduce of B bytes: each machine sends and receives 2 (W-1)/W x B
# at the link's rate (117 MB/s on 1 GbE, 1170 MB/s on 10 GbE, ~94 % of the line rate), plus
# 2 (W-1) message latencies of 50 us per bucket. Global samples/s = W x BATCH / (t + all-reduce).
echo
echo "Estimate for W machines of this kind, one rank each at a per-rank batch of $BATCH (all-reduce not overlapped with backward):"
echo
echo "| machines | link | all-reduce s per step | global samples/s | scaling efficiency |"
echo "| --- | --- | --- | --- | --- |"
awk -v s12="$s12" -v mb="$b21" -v batch="$BATCH" 'BEGIN {
  t = batch / s12; bytes = mb * 1e6; buckets = int(mb / 25) + 1
  split("2 8 32", ws, " "); split("117e6 1170e6", bw, " "); split("1 GbE,10 GbE", names, ",")
  for (i = 1; i <= 3; ++i) for (j = 1; j <= 2; ++j) {
    w = ws[i]; c = 2 * (w - 1) / w * bytes / bw[j] + 2 * (w - 1) * buckets * 50e-6
    printf "| %d | %s | %.3f | %.0f | %.0f %% |\n", w, names[j], c, w * batch / (t + c), 100 * t / (t + c)
  }
}'
echo
echo "(logs and runs in $OUT)"
