# segmap-localize on simulated drives (segmap-simulate, e.g. configs/sim/tiny.yaml).
# The tiny drive revisits its first street ~35 s after the first pass, so the loop-closure
# time filter must be shorter than the original's 60 s.
mode: online
map_scans: 400
descriptor: eigen
localizer:
  knn: 64
  time_filter_s: 20
  verification:
    resolution_m: 0.4
    min_consistent: 7
map:
  duplicate_distance_m: 2.0
  duplicate_time_window_s: 20
