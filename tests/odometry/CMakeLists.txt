# libsegmap/odometry: the LiDAR odometry, its voxel map and de-skewing (mapping/scan_deskew.hpp).
segmap_add_test(test_odometry
  test_odometry.cpp
  test_odometry_app.cpp
  analytic_world.cpp)
target_include_directories(test_odometry PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(test_odometry segmap-odometry segmap-localize)

# Benchmark (not a test): the front end's ms a scan by phase; part of 'bench'.
add_executable(bench_odometry bench_odometry.cpp)
target_link_libraries(bench_odometry PRIVATE segmap CLI11::CLI11 segmap_warnings)
set_target_properties(bench_odometry PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
function(_segmap_attach_odometry_bench)
  if(TARGET bench)
    add_dependencies(bench bench_odometry)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL _segmap_attach_odometry_bench)
