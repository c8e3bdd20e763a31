# tiny: once around one block and down its first street again, about 400 m and
# 45 s: one same-direction revisit some 35 s after the first pass. Seconds to
# generate; the tests and `scripts/demo.sh --quick` use it.
seed: 7
world:
  blocks_x: 2
  blocks_y: 2
  block_min_m: 75
  block_max_m: 90
  margin_m: 40
traffic:
  change_period_s: 20
  moving_cars: 3
drive:
  pattern: waypoints
  waypoints: "0,0 1,0 1,1 0,1 0,0 1,0"
