# segmap_node live on loopback (libsegmap/ros, docs/ros.md): only when the node is built (ROS 1 installed).
if(TARGET segmap_node)
  segmap_add_test(test_ros_node test_segmap_node.cpp test_multi_robot_ros.cpp ${PROJECT_SOURCE_DIR}/libsegmap/ros/node_support.cpp
                  LIBS segmap_ros_deps
                  TEST_PROPERTIES LABELS ros RUN_SERIAL TRUE)
  target_include_directories(test_ros_node PRIVATE ${PROJECT_SOURCE_DIR}/libsegmap/ros)
  add_dependencies(test_ros_node segmap_node segmap_map_node segmap-localize segmap-simulate)
endif()
