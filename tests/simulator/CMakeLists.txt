# The simulator's tests (needs dataset_tools, i.e. SEGMAP_BUILD_DATASET_TOOLS and Embree).
if(NOT TARGET segmap_simulator)
  return()
endif()
segmap_add_test(test_simulator test_ray_caster.cpp test_drive_odometry.cpp test_scans.cpp test_simulate_app.cpp test_realism.cpp
  test_motion_distortion.cpp
  LIBS segmap_simulator segmap_app)
add_dependencies(test_simulator segmap-simulate segmap-kitti-info)
# Segment-level figures of segmap-scan-stats (small and fast: its own target).
segmap_add_test(test_segment_stats test_segment_stats.cpp LIBS segmap_simulator segmap_app)
add_dependencies(test_segment_stats segmap-scan-stats)
