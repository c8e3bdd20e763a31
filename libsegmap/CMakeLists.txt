# libsegmap: the deployable library (no argument parsing, no YAML, no printing),
# plus segmap_app, the small static library that the executables share
# (CLI11, YAML <-> config structs, progress), and libsegmap's own executables.

# Sources by concern: every .cpp under src/<concern>/ (except src/app, which is
# segmap_app, and src/cnn, which is segmap_cnn, below). A new file needs no edit here;
# re-run cmake (CONFIGURE_DEPENDS). src/pcl is segmap_pcl, below.
file(GLOB_RECURSE SEGMAP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER SEGMAP_SOURCES EXCLUDE REGEX "/src/(app|cnn|output|pcl|rosbag|source)/")
# src/recognition/faiss_ivf.cpp: the FAISS backend of recognition/approximate_index.hpp, compiled
# only when FAISS was found (cmake/SegmapDependencies.cmake, optional).
list(FILTER SEGMAP_SOURCES EXCLUDE REGEX "/src/recognition/faiss_ivf\\.cpp$")
if(SEGMAP_HAVE_FAISS)
  list(APPEND SEGMAP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/recognition/faiss_ivf.cpp)
endif()

add_library(segmap SHARED ${SEGMAP_SOURCES})
add_library(segmap::segmap ALIAS segmap)
target_include_directories(segmap PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(segmap
  PUBLIC Eigen3::Eigen
  # First, and kept even though libsegmap calls no BLAS itself: see SEGMAP_BLAS_LIBRARY.
  PRIVATE -Wl,--push-state,--no-as-needed ${SEGMAP_BLAS_LIBRARY} -Wl,--pop-state
  PRIVATE segmap_warnings nanoflann::nanoflann Threads::Threads hdf5::hdf5_cpp hdf5::hdf5)
# The pose graph (src/localization/pose_graph.cpp); Ceres stays out of the headers.
target_link_libraries(segmap PRIVATE Ceres::ceres)
if(SEGMAP_HAVE_FAISS)
  target_link_libraries(segmap PRIVATE faiss)
  # Only the file that dispatches to the backend needs to know (the rest of libsegmap compiles the
  # same with and without FAISS, and stays cached).
  set_source_files_properties(src/recognition/approximate_index.cpp PROPERTIES COMPILE_DEFINITIONS SEGMAP_HAVE_FAISS)
endif()
set_target_properties(segmap PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME segmap)

# segmap_cnn: the TorchScript descriptor (description/cnn_descriptor.hpp, make_cnn_describer).
# A library of its own because loading LibTorch slows every program's start-up: only
# the programs that run the CNN pay it. Torch stays out of the headers.
file(GLOB SEGMAP_CNN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cnn/*.cpp)
add_library(segmap_cnn SHARED ${SEGMAP_CNN_SOURCES})
add_library(segmap::cnn ALIAS segmap_cnn)
target_link_libraries(segmap_cnn PUBLIC segmap PRIVATE ${TORCH_LIBRARIES} segmap_warnings)
set_target_properties(segmap_cnn PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME cnn)

# segmap_output: files for viewing a run (output/viewer.hpp: the browser viewer's scene, level of detail and
# chunks; output/map_export.hpp: the corrected map, its reconstruction and mesh as PLY), for segmap-localize, its
# tests and bench_viewer; above localization, whose results it writes.
file(GLOB SEGMAP_OUTPUT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/output/*.cpp)
add_library(segmap_output SHARED ${SEGMAP_OUTPUT_SOURCES})
add_library(segmap::output ALIAS segmap_output)
target_link_libraries(segmap_output PUBLIC segmap PRIVATE segmap_warnings)
set_target_properties(segmap_output PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME output)

# segmap_pcl: reading PCD/PLY point clouds through pcl::io (io/point_cloud_file.hpp; --map-cloud).
# A library of its own because libpcl_io loads VTK: only the programs that read such files pay
# for it. Only pcl_io and pcl_common are linked (PCL_LIBRARIES lists VTK and Qt targets); PCL
# stays out of the headers and is included by one source file.
file(GLOB SEGMAP_PCL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/pcl/*.cpp)
add_library(segmap_pcl SHARED ${SEGMAP_PCL_SOURCES})
add_library(segmap::pcl ALIAS segmap_pcl)
target_link_libraries(segmap_pcl PUBLIC segmap PRIVATE pcl_io pcl_common segmap_warnings)
set_target_properties(segmap_pcl PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  EXPORT_NAME pcl)

# segmap_rosbag: ROS 1 bags as scan sources and bag writing (io/rosbag_source.hpp), built when ROS 1
# is installed (cmake/SegmapDependencies.cmake). A library of its own so that only the programs that
# read bags load rosbag; no ROS header is in its public header.
file(GLOB SEGMAP_ROSBAG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/rosbag/*.cpp)
if(SEGMAP_HAVE_ROS AND SEGMAP_ROSBAG_SOURCES)
  add_library(segmap_rosbag SHARED ${SEGMAP_ROSBAG_SOURCES})
  add_library(segmap::rosbag ALIAS segmap_rosbag)
  target_link_libraries(segmap_rosbag PUBLIC segmap PRIVATE segmap_ros_deps segmap_warnings)
  set_target_properties(segmap_rosbag PROPERTIES
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
    EXPORT_NAME rosbag)
  # Installed for the programs that link it (not exported to find_package(segmap): the ROS libraries it
  # needs are found by this project's own search, cmake/SegmapDependencies.cmake).
  install(TARGETS segmap_rosbag LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()

add_library(segmap_app STATIC
  src/app/cli.cpp
  src/app/input_catalogue.cpp
  src/app/progress.cpp
  src/app/viewer_page.cpp
  src/app/yaml_config.cpp)
target_link_libraries(segmap_app PUBLIC segmap yaml-cpp CLI11::CLI11 PRIVATE segmap_warnings)

# segmap_source: the options that choose a drive's scans (app/scan_source.hpp: a KITTI folder, a folder
# of scan files, a bag), for the programs that read drives. Links segmap_pcl (PCD/PLY scans) and, when
# ROS was found, segmap_rosbag.
add_library(segmap_source STATIC src/source/scan_source.cpp)
target_link_libraries(segmap_source PUBLIC segmap_app segmap_pcl PRIVATE segmap_warnings)
if(TARGET segmap_rosbag)
  target_link_libraries(segmap_source PUBLIC segmap_rosbag)
  target_compile_definitions(segmap_source PRIVATE SEGMAP_HAVE_ROSBAG)
endif()

# segmap_add_app(NAME source...) : an executable linked with segmap_app, installed.
function(segmap_add_app name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE segmap_app segmap_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin
                                           INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

segmap_add_app(segmap-kitti-info apps/kitti_info.cpp)
target_link_libraries(segmap-kitti-info PRIVATE segmap_source)
# Drives between layouts: KITTI folder, folder of PCD scans, ROS 1 bag (app/scan_source.hpp).
segmap_add_app(segmap-convert apps/convert.cpp)
target_link_libraries(segmap-convert PRIVATE segmap_source)
if(TARGET segmap_rosbag)
  target_compile_definitions(segmap-convert PRIVATE SEGMAP_HAVE_ROSBAG)
endif()
segmap_add_app(segmap-segment apps/segment.cpp)
target_link_libraries(segmap-segment PRIVATE segmap_source)
segmap_add_app(segmap-localize apps/localize.cpp apps/localize_online.cpp apps/localize_map_query.cpp
               apps/localize_map_export.cpp apps/localize_robots.cpp apps/localize_timing.cpp
               apps/localize_viewer.cpp apps/localize_odometry.cpp)
target_link_libraries(segmap-localize PRIVATE segmap_cnn segmap_output segmap_pcl segmap_source)
# The browser viewer's page (viewer/CMakeLists.txt, docs/viewer.md): built with segmap-localize when three.js is there.
add_subdirectory(viewer)
if(TARGET segmap_viewer_page)
  add_dependencies(segmap-localize segmap_viewer_page)
endif()
# Where the plotting script lives (experiments/localize_plots.py); --plot-script overrides it.
target_compile_definitions(segmap-localize PRIVATE SEGMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Map files from the command line: info, merge, subset, convert, export (localization/map_tools.hpp).
segmap_add_app(segmap-map apps/map_tool.cpp)
segmap_add_app(segmap-odometry apps/odometry.cpp)
target_link_libraries(segmap-odometry PRIVATE segmap_source)
target_compile_definitions(segmap-odometry PRIVATE SEGMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
segmap_add_app(segmap-eval apps/eval.cpp apps/eval_scan_pairs.cpp)
target_link_libraries(segmap-eval PRIVATE segmap_cnn)
target_compile_definitions(segmap-eval PRIVATE
  SEGMAP_PLOT_EVAL_SCRIPT="${PROJECT_SOURCE_DIR}/experiments/plot_eval.py"
  SEGMAP_PLOT_SCAN_PAIRS_SCRIPT="${PROJECT_SOURCE_DIR}/experiments/plot_scan_pairs.py")
install(PROGRAMS ${PROJECT_SOURCE_DIR}/experiments/plot_eval.py ${PROJECT_SOURCE_DIR}/experiments/plot_scan_pairs.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/segmap)

# --- install as a CMake package: find_package(segmap) gives segmap::segmap ---
include(CMakePackageConfigHelpers)
install(TARGETS segmap segmap_cnn segmap_output segmap_pcl EXPORT segmapTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/segmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  PATTERN "app" EXCLUDE)
install(EXPORT segmapTargets NAMESPACE segmap:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/segmap)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/segmapConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/segmapConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/segmap)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/segmapConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/segmapConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/segmapConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/segmap)
add_subdirectory(ros)
add_subdirectory(python)
