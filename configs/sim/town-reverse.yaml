# town-reverse: a KITTI 08-like sequence. 3.2 km through a 5 x 5 block town; each
# loop is driven again later in the opposite direction, so most revisits see the
# places from the other side of the street, the hard case for place recognition.
seed: 2
world:
  blocks_x: 5
  blocks_y: 5
drive:
  pattern: reverse
  loops: 2
  length_m: 3200
