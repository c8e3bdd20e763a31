segmap_add_test(test_localization
  test_descriptor_index.cpp
  test_max_clique.cpp
  test_geometry.cpp
  test_segment_map.cpp
  test_pose_graph.cpp
  test_scan_context.cpp
  test_end_to_end.cpp
  test_kitti_fixtures.cpp
  test_localize_app.cpp
  synthetic_drive.cpp)
add_dependencies(test_localization segmap-localize)
