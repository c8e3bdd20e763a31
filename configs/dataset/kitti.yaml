# segmap-dataset extract on real KITTI odometry sequences (ground-truth poses as "GPS").
# Every key not named here keeps its documented default: see
#   segmap-dataset extract --print-config
segmentation:
  segmenter: euclidean
correspondences:
  max_centroid_distance_m: 3.0   # paper: centroids within 3 m
  min_jaccard: 0.3               # paper: Jaccard index of the 3D convex hulls >= 0.3
  min_time_gap_s: 30.0           # complete observations closer in time are the same visit
classes:
  min_completeness: 0.05         # paper: observations under 5 % of the final size dropped
  min_observations: 2
  validation_fraction: 0.3333333333333333
