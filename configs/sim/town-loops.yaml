# town-loops: a KITTI 00-like sequence. 3.7 km through a 6 x 5 block town, about
# 7 minutes at 10 Hz, repeatedly driving three overlapping loops in their own
# direction: many same-direction revisits, minutes apart, with parked cars that
# changed in between and moving cars around.
seed: 1
world:
  blocks_x: 6
  blocks_y: 5
drive:
  pattern: loops
  loops: 3
  length_m: 3700
