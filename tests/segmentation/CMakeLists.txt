segmap_add_test(test_segmentation
  synthetic_scene.cpp
  test_incremental_segmentation.cpp
  LIBS nanoflann::nanoflann)
