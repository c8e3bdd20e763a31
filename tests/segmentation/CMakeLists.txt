segmap_add_test(test_segmentation
  synthetic_scene.cpp
  test_incremental_segmentation.cpp
  test_ground_removal.cpp
  test_eigenvalue_features.cpp
  test_local_map.cpp
  test_segment_export.cpp
  test_segment_app.cpp
  LIBS nanoflann::nanoflann ${PCL_LIBRARIES})
target_include_directories(test_segmentation SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
add_dependencies(test_segmentation segmap-segment)
