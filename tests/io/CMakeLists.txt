segmap_add_test(test_io test_binary.cpp test_kitti.cpp test_kitti_deskew.cpp test_kitti_fixtures.cpp test_semantic_classes.cpp
  test_point_cloud2.cpp
  LIBS nanoflann::nanoflann)
add_dependencies(test_io segmap-kitti-info)
# Folders of scan files, trajectory files, the command-line choice of a source, segmap-convert.
segmap_add_test(test_scan_sources test_scan_sources.cpp LIBS segmap_source pcl_io pcl_common)
add_dependencies(test_scan_sources segmap-convert)
# The PLY/PCD and mesh writers (io/cloud_export.hpp), read back with PCL's readers.
segmap_add_test(test_cloud_export test_cloud_export.cpp LIBS ${PCL_LIBRARIES})
target_include_directories(test_cloud_export SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
