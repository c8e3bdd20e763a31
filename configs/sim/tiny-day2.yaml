# tiny-day2: the town of tiny.yaml (same seed and world), driven again on another route on
# another day. It starts where tiny's drive starts, in the same direction (poses/ and odometry/
# are relative to the first scan, so both drives' ground truth is in the same frame), then
# leaves tiny's block for new streets and comes back the other way round:
#   0,0 -> 1,0          tiny's first street, same direction
#   1,0 -> 2,0 -> 2,1 -> 1,1   streets tiny never drove (seen from crossings at most)
#   1,1 -> 1,0 -> 0,0 -> 0,1 -> 1,1   tiny's block, opposite direction
# Days later: another drive seed (drive.variant 1: other moving cars, sensor noise, odometry
# drift), and the parked cars change much more: every 10 s, each parked car out of sensor range
# leaves (or comes back) with probability 0.3 and is re-parked in its slot with probability 0.3
# (tiny: 0.03 each every 20 s), so most cars away from the start are moved or gone.
# Build the day-1 map from tiny.yaml and localize this drive against it: docs/localization.md, "Day 2".
seed: 7
world:
  blocks_x: 2
  blocks_y: 2
  block_min_m: 75
  block_max_m: 90
  margin_m: 40
traffic:
  change_period_s: 10
  parked_vanish_prob: 0.3
  parked_move_prob: 0.3
  moving_cars: 3
drive:
  pattern: waypoints
  waypoints: "0,0 1,0 2,0 2,1 1,1 1,0 0,0 0,1 1,1"
  variant: 1
