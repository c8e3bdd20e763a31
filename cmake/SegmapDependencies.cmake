# Every dependency comes from a Debian 12 package (scripts/install-deps.sh
# installs them all). Found here once so that all components agree.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(Threads REQUIRED)
find_package(Qhull REQUIRED)        # Qhull::qhullcpp Qhull::qhull_r
find_package(Ceres REQUIRED)        # Ceres::ceres
# Debian's Ceres links ATLAS's libf77blas.so.3. In a program that loads libsegmap and LibTorch,
# LibTorch's sgemm_ would then bind to ATLAS, ahead of the OpenBLAS that LibTorch was built for
# (2x slower training, 3x slower fully connected layers). libsegmap therefore lists the system BLAS
# (libblas.so.3: the alternative that libopenblas0-openmp provides) before Ceres, so it comes
# first in the dynamic linker's search order. Checked by the test "sgemm_ binds to OpenBLAS".
find_library(SEGMAP_BLAS_LIBRARY NAMES libblas.so.3 blas REQUIRED)
# FAISS (optional, libfaiss-dev; Debian 12: 1.7.3, a static libfaiss.a built -fPIC that needs OpenMP):
# the approximate index of recognition/approximate_index.hpp. Without it libsegmap builds
# as before and map.index: faiss-ivf is a ConfigError. -DSEGMAP_WITH_FAISS=OFF ignores an installed one.
option(SEGMAP_WITH_FAISS "Use FAISS for the approximate map index when it is installed" ON)
set(SEGMAP_HAVE_FAISS OFF)
if(SEGMAP_WITH_FAISS)
  find_package(OpenMP QUIET COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    find_package(faiss CONFIG QUIET)
  endif()
  if(faiss_FOUND AND TARGET faiss)
    set(SEGMAP_HAVE_FAISS ON)
    message(STATUS "FAISS found (${faiss_DIR}): approximate map index enabled")
  else()
    message(STATUS "FAISS not found: approximate map index disabled (map.index: exact)")
  endif()
endif()
# ROS 1 (optional; scripts/install-deps.sh --ros installs Debian's packages): segmap_rosbag (bags as scan
# sources, io/rosbag_source.hpp) and the ROS node. Debian's ROS libraries ship no usable CMake or
# pkg-config files for rosbag_storage (its .pc names pluginlib, which has none), so they are found one
# by one here into the interface target segmap_ros_deps. -DSEGMAP_WITH_ROS=OFF ignores an installed ROS.
option(SEGMAP_WITH_ROS "Build the ROS 1 bag reader and node when Debian's ROS packages are installed" ON)
# scripts/test.sh sets it: there a missing ROS is an install step that failed, not a choice.
option(SEGMAP_REQUIRE_ROS "Fail the configuration when ROS 1 is not found" OFF)
set(SEGMAP_HAVE_ROS OFF)
if(SEGMAP_WITH_ROS)
  find_path(SEGMAP_ROS_INCLUDE_DIR rosbag/bag.h)
  find_path(SEGMAP_ROS_MSGS_INCLUDE_DIR sensor_msgs/PointCloud2.h)

  set(_segmap_ros_libs rosbag_storage roscpp roscpp_serialization rostime cpp_common rosconsole
                       console_bridge roslz4 xmlrpcpp tf2 tf2_ros)
  set(_segmap_ros_found TRUE)
  # rosbag/bag.h includes pluginlib's headers, and they include class_loader's, ament_index_cpp's,
  # rcutils' and rcpputils': Debian puts each one folder deeper (/usr/include/NAME/NAME/...).
  set(SEGMAP_ROS_NESTED_INCLUDE_DIRS)
  foreach(_p pluginlib class_loader ament_index_cpp rcutils rcpputils)
    find_path(SEGMAP_ROS_NESTED_${_p} ${_p} PATH_SUFFIXES ${_p} NO_CMAKE_PATH NO_CMAKE_ENVIRONMENT_PATH)
    if(SEGMAP_ROS_NESTED_${_p} AND IS_DIRECTORY ${SEGMAP_ROS_NESTED_${_p}}/${_p})
      list(APPEND SEGMAP_ROS_NESTED_INCLUDE_DIRS ${SEGMAP_ROS_NESTED_${_p}})
    else()
      set(_segmap_ros_found FALSE)
    endif()
  endforeach()
  set(SEGMAP_ROS_LIBRARIES)
  foreach(_l ${_segmap_ros_libs})
    find_library(SEGMAP_ROS_LIB_${_l} ${_l})
    if(SEGMAP_ROS_LIB_${_l})
      list(APPEND SEGMAP_ROS_LIBRARIES ${SEGMAP_ROS_LIB_${_l}})
    else()
      set(_segmap_ros_found FALSE)
    endif()
  endforeach()
  find_package(Boost QUIET COMPONENTS filesystem system thread chrono regex)
  if(SEGMAP_ROS_INCLUDE_DIR AND SEGMAP_ROS_MSGS_INCLUDE_DIR AND _segmap_ros_found AND Boost_FOUND)
    set(SEGMAP_HAVE_ROS ON)
    add_library(segmap_ros_deps INTERFACE)
    target_include_directories(segmap_ros_deps SYSTEM INTERFACE ${SEGMAP_ROS_INCLUDE_DIR} ${SEGMAP_ROS_MSGS_INCLUDE_DIR}
                               ${SEGMAP_ROS_NESTED_INCLUDE_DIRS})
    target_link_libraries(segmap_ros_deps INTERFACE ${SEGMAP_ROS_LIBRARIES} Boost::filesystem Boost::system
                          Boost::thread Boost::chrono Boost::regex)
    message(STATUS "ROS 1 found (${SEGMAP_ROS_INCLUDE_DIR}): bag sources and segmap_node enabled")
  else()
    message(STATUS "ROS 1 not found: no bag sources, no segmap_node (scripts/install-deps.sh --ros installs them)")
  endif()
endif()
if(SEGMAP_REQUIRE_ROS AND NOT SEGMAP_HAVE_ROS)
  message(FATAL_ERROR "SEGMAP_REQUIRE_ROS: ROS 1 not found (rosbag/bag.h, sensor_msgs/PointCloud2.h, the ROS libraries): "
                      "scripts/install-deps.sh --ros installs them")
endif()
if(SEGMAP_BUILD_DATASET_TOOLS)
  find_package(embree 3 REQUIRED)   # target: embree
endif()
# LibTorch (CPU): the trainer, and libsegmap's TorchScript descriptor.
find_package(Torch REQUIRED)        # ${TORCH_LIBRARIES}, ${TORCH_INCLUDE_DIRS}
# Distributed segmap-train: ProcessGroupGloo is compiled into libtorch_cpu, but its header includes Gloo's.
find_path(SEGMAP_GLOO_INCLUDE_DIR gloo/rendezvous/store.h)
if(NOT SEGMAP_GLOO_INCLUDE_DIR)
  message(FATAL_ERROR "gloo/rendezvous/store.h not found: apt-get install libgloo-dev (scripts/install-deps.sh)")
endif()
# PCL: its I/O for segmap_pcl (PCD/PLY prior maps, --map-cloud); the tests also use it as an oracle
# and for ICP. Its find is slow and lists many VTK targets: link only the components needed.
set(_segmap_pcl_components common io)
if(SEGMAP_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  list(APPEND _segmap_pcl_components search kdtree filters segmentation registration)
endif()
find_package(PCL 1.13 REQUIRED COMPONENTS ${_segmap_pcl_components})
