# ROS 1 bags as scan sources (libsegmap/src/rosbag, io/rosbag_source.hpp): built when CMake found ROS 1
# (cmake/SegmapDependencies.cmake, SEGMAP_HAVE_ROS). The tests write their bags with rosbag's own API.
if(TARGET segmap_rosbag)
  segmap_add_test(test_rosbag test_rosbag_source.cpp LIBS segmap_rosbag segmap_ros_deps)
endif()
