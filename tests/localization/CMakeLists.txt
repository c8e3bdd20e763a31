# libsegmap/localization (recognition's own tests: tests/recognition).
segmap_add_test(test_localization
  test_pose_graph.cpp
  test_scan_context.cpp
  test_end_to_end.cpp
  test_localizer_worker.cpp
  test_segmap_system.cpp
  test_multi_robot.cpp
  test_central_map_query.cpp
  test_map_file.cpp
  test_map_tool.cpp
  test_map_cloud.cpp
  test_real_kitti.cpp
  test_localize_app.cpp
  test_query_evaluation.cpp
  test_statistics_and_gate.cpp
  test_localization_script.cpp
  test_city_script.cpp
  synthetic_drive.cpp
  # test_map_cloud.cpp writes its clouds with PCL (pcl_io, pcl_common: not PCL_LIBRARIES).
  # test_localize_app.cpp parses the summaries with yaml-cpp, test_map_tool.cpp segmap-map info's output.
  LIBS segmap_pcl pcl_io pcl_common yaml-cpp)
add_dependencies(test_localization segmap-localize segmap-map segmap-simulate)
# Map files holding a FAISS index: only when CMake found FAISS.
if(SEGMAP_HAVE_FAISS)
  target_sources(test_localization PRIVATE test_map_file_faiss.cpp)
endif()

# Benchmark (not a test): per-scan latency of the localization pipeline; part of 'bench'.
add_executable(bench_localization bench_localization.cpp)
target_link_libraries(bench_localization PRIVATE segmap segmap_cnn CLI11::CLI11 segmap_warnings)
set_target_properties(bench_localization PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
function(_segmap_attach_localization_bench)
  if(TARGET bench)
    add_dependencies(bench bench_localization)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL _segmap_attach_localization_bench)

# GCC 12 under the sanitizers (scripts/test.sh --sanitize) reports libstdc++'s own <regex> as
# maybe-uninitialized, a false positive of the instrumented code (the plain build has no such warning).
if(SEGMAP_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(test_map_cloud.cpp test_localize_app.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
