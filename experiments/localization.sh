#!/usr/bin/env bash
# The localization head-to-head (docs/localization.md, "Experiments"):
# map-then-query on the same queries for SegMap with the CNN descriptor, SegMini (when a model
# is given), the eigenvalue descriptor, Scan Context and Scan Context + ICP, on a drive with
# same-direction revisits (town-loops) and one with opposite-direction revisits (town-reverse),
# plus online loop closure on town-loops (many revisits); writes OUT/README.md with the tables
# and figures and OUT/commands.txt with every command it ran.
#
#   experiments/localization.sh OUT [--model M] [--segmini M] [--kitti DIR] [--data DIR]
#                                   [--map-scans N] [--no-online] [--keep-data] [--force]
#
#   --model M      SegMap CNN (TorchScript from segmap-train); default: demo-out/runs/segmap/model.pt
#                  if it exists. Without a model the CNN rows are left out (said so in README.md).
#   --segmini M    also a SegMini model.
#   --kitti DIR    real KITTI (the official odometry layout: DIR/sequences/NN, DIR/poses/NN.txt):
#                  sequences 00 and 08 instead of the simulated drives (the paper's setting);
#                  online loop closure only when DIR/odometry/00.txt exists.
#   --data DIR     where the simulated drives go (about 10 GB each; default OUT/sim); drives
#                  already simulated there (DIR/NAME/.done) are reused.
#   --map-scans N  scans that build each map (default 3000, the paper's).
#   --keep-data    keep the simulated drives (default: deleted at the end).
#   --force        redo every step (default: a rerun into the same OUT reuses each step that
#                  completed, OUT/.done-STEP; e.g. adding --segmini runs only the SegMini steps;
#                  a step is reused whatever the options: a different --model needs --force).
#
# Heavy steps run under nice -n 10, one after another. Same seed, same output. Took 27 min on
# the shared 2-core machine with CNN and SegMini (docs/benchmarks.md, "Localization", has the timings).
set -euo pipefail
SRC=$(cd "$(dirname "$0")/.." && pwd)
BUILD_DIR=${SEGMAP_BUILD_DIR:-$SRC/build}
BIN=$BUILD_DIR/bin
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3

OUT=""
MODEL=""
MODEL_SET=0
SEGMINI=""
KITTI=""
DATA=""
MAP_SCANS=3000
ONLINE=1
KEEP=0
FORCE=0
while [ $# -gt 0 ]; do
  case "$1" in
    --model) MODEL=$2; MODEL_SET=1; shift 2 ;;
    --segmini) SEGMINI=$2; shift 2 ;;
    --kitti) KITTI=$2; shift 2 ;;
    --data) DATA=$2; shift 2 ;;
    --map-scans) MAP_SCANS=$2; shift 2 ;;
    --no-online) ONLINE=0; shift ;;
    --keep-data) KEEP=1; shift ;;
    --force) FORCE=1; shift ;;
    -h|--help) sed -n '2,27p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "localization.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
    *) [ -z "$OUT" ] || { echo "localization.sh: one OUT folder only ('$1')" >&2; exit 2; }; OUT=$1; shift ;;
  esac
done
[ -n "$OUT" ] || { echo "localization.sh: usage: experiments/localization.sh OUT [--model M] [--kitti DIR] (try --help)" >&2; exit 2; }
case "$MAP_SCANS" in ''|*[!0-9]*) echo "localization.sh: --map-scans '$MAP_SCANS' is not a number" >&2; exit 2 ;; esac
if [ "$MODEL_SET" = 0 ] && [ -f "$SRC/demo-out/runs/segmap/model.pt" ]; then MODEL=$SRC/demo-out/runs/segmap/model.pt; fi
for m in "$MODEL" "$SEGMINI"; do
  [ -z "$m" ] || [ -f "$m" ] || { echo "localization.sh: model '$m' does not exist" >&2; exit 2; }
done
if [ -n "$KITTI" ]; then
  for s in 00 08; do
    [ -d "$KITTI/sequences/$s" ] || { echo "localization.sh: $KITTI/sequences/$s is missing (official KITTI odometry layout expected)" >&2; exit 2; }
    [ -f "$KITTI/poses/$s.txt" ] || { echo "localization.sh: $KITTI/poses/$s.txt is missing (ground truth needed)" >&2; exit 2; }
  done
fi
for tool in segmap-simulate segmap-localize; do
  [ -x "$BIN/$tool" ] || { echo "localization.sh: $BIN/$tool is missing: build first (scripts/build.sh)" >&2; exit 1; }
done
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
DATA=${DATA:-$OUT/sim}
T0=$SECONDS
mkdir -p "$OUT/logs"
[ "$FORCE" = 1 ] && rm -f "$OUT"/.done-* "$OUT/times.csv" "$OUT/commands.txt"
[ -f "$OUT/times.csv" ] || echo "step,seconds" > "$OUT/times.csv"
touch "$OUT/commands.txt"

done_step() { [ -f "$OUT/.done-$1" ]; }
# run NAME CMD...: runs a heavy command niced (unless done before), logs it to OUT/commands.txt
# and OUT/logs/NAME.log, and records its wall time in OUT/times.csv.
run() {
  local name=$1; shift
  if done_step "$name"; then echo "[localization.sh] $name: done before, reused (--force to redo)"; return; fi
  local cmd
  cmd=$(echo "$*" | sed "s#$SRC/##g")
  grep -qxF -- "$cmd" "$OUT/commands.txt" || echo "$cmd" >> "$OUT/commands.txt"
  echo "[localization.sh] $name ($((SECONDS - T0)) s so far)"
  local t=$SECONDS
  if ! nice -n 10 "$@" > "$OUT/logs/$name.log" 2>&1; then
    tail -5 "$OUT/logs/$name.log" >&2
    echo "localization.sh: step '$name' failed; its log: $OUT/logs/$name.log" >&2
    exit 1
  fi
  { grep -v "^$name," "$OUT/times.csv"; echo "$name,$((SECONDS - t))"; } > "$OUT/times.csv.tmp"
  mv "$OUT/times.csv.tmp" "$OUT/times.csv"
  touch "$OUT/.done-$name"
}

# Steps of a drive that are still to do (simulate only when some are).
pending() {  # pending LABEL
  local l=$1 s
  for s in "$l-cnn" "$l-eigen" "$l-segmini" "$l-online"; do
    case "$s" in
      *-cnn) [ -n "$MODEL" ] || continue ;;
      *-segmini) [ -n "$SEGMINI" ] || continue ;;
      *-online) [ "$l" = loops ] && [ "$ONLINE" = 1 ] || continue ;;
    esac
    done_step "$s" || return 0
  done
  return 1
}

simulate() {  # simulate NAME PRESET
  local dir=$DATA/$1
  if [ -f "$dir/.done" ]; then echo "[localization.sh] reusing $dir"; return; fi
  rm -rf "$dir" "$OUT/.done-simulate-$1"
  run "simulate-$1" "$BIN/segmap-simulate" --config "$SRC/configs/sim/$2.yaml" --out "$dir" --sequence 00 --quiet
  touch "$dir/.done"
}

# Map-query for every method on one drive: KITTI_DIR SEQ LABEL.
map_query() {
  local root=$1 seq=$2 label=$3
  local common=(--kitti "$root" --sequence "$seq" --config "$SRC/configs/localize/kitti.yaml" --mode map-query
                --set "map_scans=$MAP_SCANS")
  if [ -n "$MODEL" ]; then
    run "$label-cnn" "$BIN/segmap-localize" "${common[@]}" --model "$MODEL" --baseline scancontext --out "$OUT/$label/cnn"
    run "$label-eigen" "$BIN/segmap-localize" "${common[@]}" --descriptor eigen --out "$OUT/$label/eigen"
  else
    run "$label-eigen" "$BIN/segmap-localize" "${common[@]}" --descriptor eigen --baseline scancontext --out "$OUT/$label/eigen"
  fi
  if [ -n "$SEGMINI" ]; then
    run "$label-segmini" "$BIN/segmap-localize" "${common[@]}" --model "$SEGMINI" --out "$OUT/$label/segmini"
  fi
}

online() {  # online KITTI_DIR SEQ STEP: into OUT/online
  local d=(--model "$MODEL")
  [ -n "$MODEL" ] || d=(--descriptor eigen)
  run "$3" "$BIN/segmap-localize" --kitti "$1" --sequence "$2" --config "$SRC/configs/localize/kitti.yaml" \
    --mode online --set export_map=false "${d[@]}" --out "$OUT/online"
}

if [ -n "$KITTI" ]; then
  echo "kitti: $KITTI" > "$OUT/setting.txt"
  map_query "$KITTI" 00 kitti00
  map_query "$KITTI" 08 kitti08
  if [ "$ONLINE" = 1 ] && [ -f "$KITTI/odometry/00.txt" ]; then
    online "$KITTI" 00 kitti00-online
  elif [ "$ONLINE" = 1 ]; then
    echo "[localization.sh] no $KITTI/odometry/00.txt (a drifting odometry of 00): online loop closure skipped" \
      | tee "$OUT/online-skipped.txt"
  fi
else
  echo "simulated: configs/sim/town-loops.yaml, configs/sim/town-reverse.yaml" > "$OUT/setting.txt"
  if pending loops; then
    simulate loops town-loops
    map_query "$DATA/loops" 00 loops
    if [ "$ONLINE" = 1 ]; then online "$DATA/loops" 00 loops-online; fi
    [ "$KEEP" = 1 ] || rm -rf "$DATA/loops"
  fi
  if pending reverse; then
    simulate reverse town-reverse
    map_query "$DATA/reverse" 00 reverse
    [ "$KEEP" = 1 ] || rm -rf "$DATA/reverse"
  fi
  [ "$KEEP" = 1 ] || rmdir "$DATA" 2>/dev/null || true
fi
{
  echo "model: ${MODEL:-none}"
  echo "segmini: ${SEGMINI:-none}"
  echo "map_scans: $MAP_SCANS"
  echo "git: $(git -C "$SRC" rev-parse --short HEAD 2>/dev/null || echo unknown)"
} >> "$OUT/setting.txt"
{ grep -v "^total," "$OUT/times.csv"; echo "total,$((SECONDS - T0))"; } > "$OUT/times.csv.tmp"
mv "$OUT/times.csv.tmp" "$OUT/times.csv"
"$PY" "$SRC/experiments/localization_report.py" "$OUT"
echo "[localization.sh] done in $((SECONDS - T0)) s: $OUT/README.md"
