#!/usr/bin/env bash
# The training files of experiments/real_transfer.sh's data variants, into DIR (RT_DATA there):
#   veg.h5    the demo's train town (town-loops, 2600 scans) with foliage that lets more beams in
#             (canopy and hedge density 0.6 instead of 0.9): thicker vegetation segments
#   town2.h5  another town: seed 2, smaller blocks, lower buildings, more parked cars and clutter,
#             sparser trees, hillier terrain, narrower roads
#   town3.h5  another town: seed 3, larger blocks, taller buildings, fewer cars, denser trees, more
#             fences, fewer hedges and front yards, wider roads
#   multi.h5  the demo's train.h5 + town2 + town3 (segmap-dataset merge): three towns
#
#   experiments/real_transfer_data.sh DIR      (DEMO=DIR for another demo folder; about 6 minutes a town)
# Finished files are reused; each town's scans are deleted once its segments are extracted.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${SEGMAP_BUILD_DIR:-build}/bin
DEMO=${DEMO:-demo-out}
OUT=${1:?usage: experiments/real_transfer_data.sh DIR}
mkdir -p "$OUT"

town() {  # town NAME simulate-args...
  local name=$1; shift
  [ -f "$OUT/$name.h5" ] && return 0
  rm -rf "$OUT/$name" "$OUT/$name.h5.tmp"
  "$BIN/segmap-simulate" --config configs/sim/town-loops.yaml --set output.max_scans=2600 "$@" \
    --out "$OUT/$name" --sequence 00 --quiet
  "$BIN/segmap-dataset" extract --kitti "$OUT/$name" --sequences 00 --config configs/dataset/sim.yaml \
    --out "$OUT/$name.h5"
  rm -rf "$OUT/$name"
}

town veg --set world.canopy_density=0.6 --set world.hedge_density=0.6
town town2 --seed 2 --set world.block_min_m=60 --set world.block_max_m=90 --set world.building_min_height_m=4 \
  --set world.building_max_height_m=15 --set world.parked_cars_per_100m=4 --set world.tree_spacing_m=9 \
  --set world.clutter_per_100m=14 --set world.canopy_density=0.7 --set world.hedge_density=0.75 \
  --set world.terrain_amplitude_m=3 --set world.road_width_m=10
town town3 --seed 3 --set world.block_min_m=80 --set world.block_max_m=130 --set world.building_min_height_m=8 \
  --set world.building_max_height_m=30 --set world.parked_cars_per_100m=1.5 --set world.tree_spacing_m=5 \
  --set world.tree_prob=0.7 --set world.fence_prob=0.8 --set world.hedge_prob=0.4 --set world.canopy_density=0.8 \
  --set world.front_yard_prob=0.5 --set world.road_width_m=14
[ -f "$OUT/multi.h5" ] || "$BIN/segmap-dataset" merge "$DEMO/data/train.h5" "$OUT/town2.h5" "$OUT/town3.h5" \
  --out "$OUT/multi.h5"
ls -la "$OUT"/*.h5
