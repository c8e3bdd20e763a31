# Planar structure (indoor rooms, facades): no ground removal, smoothness region growing on
# normals and curvature; the floor and walls become segments of their own.
local_map:
  voxel_size_m: 0.1
  min_points_per_voxel: 1
  radius_m: 30
ground_removal:
  enabled: false
segmenter: smoothness
smoothness:
  growing_radius_m: 0.2
  normal_radius_m: 0.3
  min_normal_neighbours: 6
  max_angle_deg: 10
  max_curvature: 0.05
tracks:
  min_segment_points: 100
  max_segment_points: 50000
  observation_growth: 0.1
  complete_after_scans: 50
min_range_m: 0.5
