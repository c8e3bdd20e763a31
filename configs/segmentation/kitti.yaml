# Outdoor segmentation as in SegMap on KITTI: ground removal, then incremental Euclidean
# region growing. Every key is optional; these are the defaults (segmap-segment --print-config).
local_map:
  voxel_size_m: 0.1
  min_points_per_voxel: 1
  radius_m: 50
ground_removal:
  enabled: true
  cell_size_m: 1
  max_range_m: 50
  sensor_height_m: 1.73
  slab_thickness_m: 0.3
  max_slope_deg: 15
  max_step_m: 0.25
  height_above_ground_m: 0.15
  min_plane_points: 4
segmenter: euclidean
euclidean:
  growing_radius_m: 0.2
tracks:
  min_segment_points: 100
  max_segment_points: 15000
  observation_growth: 0.1
  complete_after_scans: 50
min_range_m: 2
