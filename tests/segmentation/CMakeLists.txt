segmap_add_test(test_segmentation
  synthetic_scene.cpp
  test_incremental_segmentation.cpp
  test_ground_removal.cpp
  test_eigenvalue_features.cpp
  LIBS nanoflann::nanoflann)
