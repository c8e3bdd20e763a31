#!/usr/bin/env bash
# Global localization in a map of many towns (docs/evaluation.md, "A city of towns").
#
#   experiments/city_scale.sh OUT [--towns N] [--sizes "1 5 20"] [--faiss-sizes "20"] [--model M.pt]
#                             [--query-scans N] [--knn "128 ..."] [--knn-sizes "1 20"] [--keep-scans] [--quick]
#
# 1. experiments/city_towns.py writes N town configs (seeds 1000 + i, none of which trained the model;
#    blocks, streets, buildings, vegetation and parked cars drawn per town) with map drives through every
#    street, and two query drives in towns 0-2: the same day in both directions, and a later day with the
#    parked cars moved. Every drive scans at 5 Hz (sensor.rate_hz: 5, half the scans of a 10 Hz drive).
# 2. Each town: its map drive simulated, its maps built with the CNN (--model) and the eigenvalue descriptor
#    (segmap-localize map-query, every scan a map scan, --save-map) and its map scans' Scan Context database
#    (--save-scan-context); then its map drive's scans are deleted (2.3 MB a scan; --keep-scans keeps them)
#    and the query drives simulated.
# 3. For each size S of --sizes: the maps of the first S towns merged into one (segmap-map merge, each town
#    placed by its placement in towns.csv; S = 1: each query town against its own map), and every query drive
#    localized against it (segmap-localize --map --placement) with the exact index, with FAISS IVF for the sizes
#    of --faiss-sizes, and Scan Context over the databases of the same towns' map scans. --knn: also with
#    these candidates a segment (localizer.knn; the config's is 64), at the sizes of --knn-sizes (default: the
#    smallest and the largest), with the exact index and, at the sizes of --faiss-sizes, FAISS.
# 4. experiments/city_report.py OUT: OUT/report.md, city.csv (one row a run), city_recall.png, city_time.png.
#
# Resumable: a finished step (its output file present) is not redone; a killed run goes on where it stopped.
# --quick: three tiny towns and short drives (the test suite's small city; sizes "1 3", model optional).
# --model: default demo-out/runs/segmap/model.pt (scripts/demo.sh); without a model file only the
# eigenvalue descriptor and Scan Context run.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BIN=${SEGMAP_BUILD_DIR:-$ROOT/build}/bin
PY=/usr/bin/python3

OUT=""
TOWNS=20
SIZES="1 5 20"
FAISS_SIZES=""
KNN=""
KNN_SIZES=""
MODEL="$ROOT/demo-out/runs/segmap/model.pt"
QUERY_SCANS=0
KEEP_SCANS=0
QUICK=0
while [ $# -gt 0 ]; do
  case "$1" in
    --towns) TOWNS=$2; shift 2 ;;
    --sizes) SIZES=$2; shift 2 ;;
    --faiss-sizes) FAISS_SIZES=$2; shift 2 ;;
    --knn) KNN=$2; shift 2 ;;
    --knn-sizes) KNN_SIZES=$2; shift 2 ;;
    --model) MODEL=$2; shift 2 ;;
    --query-scans) QUERY_SCANS=$2; shift 2 ;;
    --keep-scans) KEEP_SCANS=1; shift ;;
    --quick) QUICK=1; shift ;;
    -h|--help) sed -n '2,/^set -euo pipefail/{/^set/!p}' "$0"; exit 0 ;;
    -*) echo "city_scale.sh: unknown option $1" >&2; exit 2 ;;
    *) [ -z "$OUT" ] || { echo "city_scale.sh: one OUT folder, got '$OUT' and '$1'" >&2; exit 2; }; OUT=$1; shift ;;
  esac
done
[ -n "$OUT" ] || { echo "usage: experiments/city_scale.sh OUT [options] (--help)" >&2; exit 2; }
if [ "$QUICK" = 1 ]; then
  TOWNS=3
  SIZES="1 3"
fi
[ -z "$FAISS_SIZES" ] && FAISS_SIZES=${SIZES##* }  # the largest size
[ -z "$KNN_SIZES" ] && KNN_SIZES="${SIZES%% *} ${SIZES##* }"  # the smallest and the largest
for tool in segmap-simulate segmap-localize; do
  [ -x "$BIN/$tool" ] || { echo "city_scale.sh: $BIN/$tool is missing (scripts/build.sh)" >&2; exit 1; }
done
for s in $SIZES; do
  [ "$s" -ge 1 ] && [ "$s" -le "$TOWNS" ] || { echo "city_scale.sh: size $s is not within 1..$TOWNS towns" >&2; exit 2; }
done
DESCRIPTORS="eigen"
if [ -f "$MODEL" ]; then
  DESCRIPTORS="cnn eigen"
else
  echo "city_scale.sh: no model at $MODEL: the eigenvalue descriptor and Scan Context only" >&2
fi
mkdir -p "$OUT/towns" "$OUT/maps" "$OUT/runs"
CONFIG=$ROOT/configs/localize/sim.yaml
LOC=("$BIN/segmap-localize" --config "$CONFIG" --mode map-query --no-plots --no-viewer)
SIM_SET=(--set sensor.rate_hz=5)

describer_args() {  # descriptor -> segmap-localize flags
  if [ "$1" = cnn ]; then echo "--model $MODEL"; else echo "--descriptor eigen"; fi
}

"$PY" experiments/city_towns.py "$OUT/towns" "$TOWNS" $([ "$QUICK" = 1 ] && echo --quick)
mapfile -t TOWN_ROWS < <(tail -n +2 "$OUT/towns/towns.csv")
town_field() {  # town index, column (1 town, 4 placement, 5 queries)
  echo "${TOWN_ROWS[$1]}" | "$PY" -c "import csv,sys; print(next(csv.reader(sys.stdin))[$2 - 1])"
}

# --- 2. towns ------------------------------------------------------------------------------------------
t0=$(date +%s)
built=0
for ((t = 0; t < TOWNS; t++)); do
  name=$(town_field "$t" 1)
  dir=$OUT/towns/$name
  kitti=$dir/kitti
  if [ ! -f "$dir/done" ]; then
    "$BIN/segmap-simulate" --config "$dir/map.yaml" "${SIM_SET[@]}" --out "$kitti" --sequence 00 --quiet
    for d in $DESCRIPTORS; do
      [ -f "$dir/map-$d.map" ] && continue
      sc=()
      [ "$d" = eigen ] && sc=(--baseline scancontext --save-scan-context "$dir/scancontext.db" --set scan_context.icp.enabled=false)
      # shellcheck disable=SC2046
      "${LOC[@]}" --kitti "$kitti" --sequence 00 $(describer_args "$d") --set map_scans=100000000 "${sc[@]}" \
        --save-map "$dir/map-$d.map.part" --out "$dir/build-$d" >"$dir/build-$d.log" 2>&1 ||
        { tail -5 "$dir/build-$d.log" >&2; exit 1; }
      mv "$dir/map-$d.map.part" "$dir/map-$d.map"
    done
    if [ "$(town_field "$t" 5)" = 1 ]; then
      for q in 1 2; do
        "$BIN/segmap-simulate" --config "$dir/q$q.yaml" "${SIM_SET[@]}" --out "$kitti" --sequence "0$q" --quiet
      done
    fi
    [ "$KEEP_SCANS" = 1 ] || rm -rf "$kitti/sequences/00/velodyne" "$kitti/sequences/00/labels"
    touch "$dir/done"
    built=$((built + 1))
  fi
  now=$(date +%s)
  eta="ETA $(( (now - t0) / (built > 0 ? built : 1) * (TOWNS - t - 1) )) s"
  [ "$built" = 0 ] && eta="built before"
  echo "city_scale: town $((t + 1))/$TOWNS ($name) ready; $((now - t0)) s so far, $eta" >&2
done

# --- 3. city maps and queries --------------------------------------------------------------------------
[ -x "$BIN/segmap-map" ] || { echo "city_scale.sh: $BIN/segmap-map is missing (scripts/build.sh)" >&2; exit 1; }
query_towns=()
for ((t = 0; t < TOWNS; t++)); do [ "$(town_field "$t" 5)" = 1 ] && query_towns+=("$t"); done
for s in $SIZES; do
  for d in $DESCRIPTORS; do
    if [ "$s" -gt 1 ] && [ ! -f "$OUT/maps/city$s-$d.map" ]; then
      inputs=()
      for ((t = 0; t < s; t++)); do
        inputs+=("$OUT/towns/$(town_field "$t" 1)/map-$d.map@$(town_field "$t" 4)")
      done
      "$BIN/segmap-map" merge --out "$OUT/maps/city$s-$d.map" "${inputs[@]}"
    fi
    # Runs: exact, FAISS at the sizes of --faiss-sizes, with each --knn at the sizes of --knn-sizes (both indexes).
    indexes="exact"
    for f in $FAISS_SIZES; do [ "$f" = "$s" ] && indexes="$indexes faiss"; done
    for f in $KNN_SIZES; do
      [ "$f" = "$s" ] || continue
      for k in $KNN; do
        indexes="$indexes exact-k$k"
        for g in $FAISS_SIZES; do [ "$g" = "$s" ] && indexes="$indexes faiss-k$k"; done
      done
    done
    for index in $indexes; do
      for t in "${query_towns[@]}"; do
        [ "$s" = 1 ] || [ "$t" -lt "$s" ] || continue  # size 1: every query town against its own map
        name=$(town_field "$t" 1)
        if [ "$s" = 1 ]; then
          map=$OUT/towns/$name/map-$d.map place="0,0,0,0" dbs=("$OUT/towns/$name/scancontext.db")
        else
          map=$OUT/maps/city$s-$d.map place=$(town_field "$t" 4) dbs=()
          for ((m = 0; m < s; m++)); do
            dbs+=("$OUT/towns/$(town_field "$m" 1)/scancontext.db@$(town_field "$m" 4)")
          done
        fi
        for q in 1 2; do
          run=$OUT/runs/s$s-$d-$index/$name-q$q
          [ -f "$run/summary.yaml" ] && continue
          extra=()
          if [ "${index%%-k*}" = faiss ]; then
            # FAISS IVF-SQ8 from the first segment on, about 64 segments a list (at most 1024 lists).
            segments=$("$BIN/segmap-map" info "$map" | sed -n 's/^ *segments: *\([0-9]*\).*/\1/p' | head -1)
            nlist=$(( segments / 64 )); [ "$nlist" -lt 16 ] && nlist=16; [ "$nlist" -gt 1024 ] && nlist=1024
            extra+=(--set map.index.type=faiss-ivf --set map.index.exact_below=256 --set map.index.nlist="$nlist")
          fi
          [ "$QUERY_SCANS" -gt 0 ] && extra+=(--set max_scans="$QUERY_SCANS")
          [ "${index#*-k}" != "$index" ] && extra+=(--set localizer.knn="${index#*-k}")
          if [ "$d" = eigen ] && [ "$index" = exact ]; then  # Scan Context once a size
            extra+=(--baseline scancontext)
            for db in "${dbs[@]}"; do extra+=(--scan-context "$db"); done
          fi
          mkdir -p "$(dirname "$run")"
          # shellcheck disable=SC2046
          "${LOC[@]}" --kitti "$OUT/towns/$name/kitti" --sequence "0$q" $(describer_args "$d") --map "$map" \
            --placement "$place" "${extra[@]}" --out "$run.part" >"$run.log" 2>&1 ||
            { tail -5 "$run.log" >&2; exit 1; }
          rm -rf "$run" && mv "$run.part" "$run"
          echo "city_scale: size $s $d $index $name q$q done" >&2
        done
      done
    done
  done
done

# --- 4. report ----------------------------------------------------------------------------------------
"$PY" experiments/city_report.py "$OUT"
echo "city_scale: $OUT/report.md"
