# segmap-localize on KITTI-like sequences (real KITTI, or segmap-simulate's town presets).
# Paper values: k = 64 neighbours, 7 consistent correspondences, resolution 0.4 m, map from
# the first 3000 scans and queries from the rest; original release: 60 s loop-closure
# time filter, loop-closure sigmas 0.05 m / 0.015 rad with a Cauchy loss.
mode: map-query
map_scans: 3000
descriptor: eigen
segmentation:
  local_map:
    radius_m: 50
localizer:
  knn: 64
  describe_growth: 0.1
  time_filter_s: 60
  verification:
    resolution_m: 0.4
    min_consistent: 7
map:
  duplicate_distance_m: 2.0
  duplicate_time_window_s: 60
pose_graph:
  loop_sigma_m: 0.05
  loop_sigma_rad: 0.05
  robust_loss: huber
