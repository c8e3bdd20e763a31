segmap_add_test(test_io test_kitti.cpp test_kitti_deskew.cpp test_kitti_fixtures.cpp test_semantic_classes.cpp
  LIBS nanoflann::nanoflann)
add_dependencies(test_io segmap-kitti-info)
