# The drive through every source: segmap-localize on a bag and on a folder of PCD scans (both written by
# segmap-convert from a KITTI folder) against the KITTI folder itself. Needs the bag writer (ROS 1).
if(TARGET segmap_rosbag)
  segmap_add_test(test_sources_e2e test_sources_e2e.cpp ${PROJECT_SOURCE_DIR}/tests/localization/synthetic_drive.cpp
    LIBS yaml-cpp)
  target_include_directories(test_sources_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests/localization)
  add_dependencies(test_sources_e2e segmap-localize segmap-convert segmap-segment)
endif()
