# segmap_node: SegMap's online system live on ROS 1 (docs/ros.md). Built only when Debian's ROS 1 packages
# are installed (cmake/SegmapDependencies.cmake: SEGMAP_HAVE_ROS, the interface target segmap_ros_deps).
if(SEGMAP_HAVE_ROS)
  # Header-only messages and services the node uses beyond segmap_ros_deps' libraries.
  find_path(SEGMAP_ROS_NODE_MSGS_INCLUDE_DIR NAMES std_srvs/Trigger.h visualization_msgs/MarkerArray.h nav_msgs/Path.h)
  if(NOT SEGMAP_ROS_NODE_MSGS_INCLUDE_DIR OR NOT EXISTS ${SEGMAP_ROS_NODE_MSGS_INCLUDE_DIR}/visualization_msgs/MarkerArray.h
     OR NOT EXISTS ${SEGMAP_ROS_NODE_MSGS_INCLUDE_DIR}/nav_msgs/Path.h)
    message(STATUS "segmap_node: std_srvs, visualization_msgs or nav_msgs headers missing: no segmap_node "
                   "(scripts/install-deps.sh --ros)")
    return()
  endif()
  segmap_add_app(segmap_node segmap_node.cpp node_support.cpp)
  target_link_libraries(segmap_node PRIVATE segmap_cnn segmap_ros_deps)
  target_include_directories(segmap_node SYSTEM PRIVATE ${SEGMAP_ROS_NODE_MSGS_INCLUDE_DIR})
  # segmap_map_node: the central node of robots on separate machines (docs/ros.md, "Robots on separate machines").
  segmap_add_app(segmap_map_node segmap_map_node.cpp)
  target_link_libraries(segmap_map_node PRIVATE segmap_cnn segmap_ros_deps)
  target_include_directories(segmap_map_node SYSTEM PRIVATE ${SEGMAP_ROS_NODE_MSGS_INCLUDE_DIR})

  # The ROS package roslaunch needs to find the node (`roslaunch segmap_ros segmap.launch`, with this folder on
  # ROS_PACKAGE_PATH): package.xml, the node as lib/segmap_node, launch/, rviz/ and config/ (segmap-localize's
  # configs), as links into the build and source trees; on install the same under share/segmap_ros.
  set(_pkg ${CMAKE_BINARY_DIR}/ros/segmap_ros)
  file(MAKE_DIRECTORY ${_pkg}/lib)
  configure_file(package.xml.in ${_pkg}/package.xml @ONLY)
  # Folders of links to files: roslaunch finds `segmap.launch` by walking the package, which does not descend
  # into linked folders.
  foreach(_sub launch rviz config)
    if(IS_SYMLINK ${_pkg}/${_sub})
      file(REMOVE ${_pkg}/${_sub})
    endif()
    file(MAKE_DIRECTORY ${_pkg}/${_sub})
  endforeach()
  file(GLOB _files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/launch/*.launch ${CMAKE_CURRENT_SOURCE_DIR}/rviz/*.rviz
                                     ${PROJECT_SOURCE_DIR}/configs/localize/*.yaml)
  foreach(_f ${_files})
    get_filename_component(_name ${_f} NAME)
    get_filename_component(_dir ${_f} DIRECTORY)
    get_filename_component(_sub ${_dir} NAME)
    if(_sub STREQUAL "localize")
      set(_sub config)
    endif()
    file(CREATE_LINK ${_f} ${_pkg}/${_sub}/${_name} SYMBOLIC)
  endforeach()
  file(CREATE_LINK ${CMAKE_BINARY_DIR}/bin/segmap_node ${_pkg}/lib/segmap_node SYMBOLIC)
  file(CREATE_LINK ${CMAKE_BINARY_DIR}/bin/segmap_map_node ${_pkg}/lib/segmap_map_node SYMBOLIC)

  set(_share ${CMAKE_INSTALL_DATADIR}/segmap_ros)
  install(FILES ${_pkg}/package.xml DESTINATION ${_share})
  install(DIRECTORY launch rviz DESTINATION ${_share})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/localize/ DESTINATION ${_share}/config)
  install(CODE "file(MAKE_DIRECTORY \$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${_share}/lib)
  file(CREATE_LINK ../../../${CMAKE_INSTALL_BINDIR}/segmap_node \$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${_share}/lib/segmap_node SYMBOLIC)")
endif()
