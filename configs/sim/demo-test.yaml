# demo-test: the demo's test drive (scripts/demo.sh), in the town of town-reverse (seed 2; the train
# drive's town-loops town is another). 1.4 km, 1804 scans: one block driven twice in its own direction,
# then, after a detour around the neighbouring block, once the other way round, so that loop closure and
# global localization meet both cases: 489 scans revisit in the same direction, 462 in the opposite one
# (within 5 m of a place passed more than 30 s earlier). The first pass (scans 0-499) is the map of the
# demo's global localization; the rest are its queries.
seed: 2
world:
  blocks_x: 5
  blocks_y: 5
drive:
  pattern: waypoints
  waypoints: "2,2 3,2 3,3 2,3 2,2 3,2 3,3 2,3 2,2 1,2 1,3 2,3 3,3 3,2 2,2 2,3"
