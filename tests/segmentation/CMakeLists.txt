segmap_add_test(test_segmentation
  synthetic_scene.cpp
  test_incremental_segmentation.cpp
  test_ground_removal.cpp
  test_segment_app.cpp
  LIBS nanoflann::nanoflann ${PCL_LIBRARIES})
target_include_directories(test_segmentation SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
add_dependencies(test_segmentation segmap-segment)

# Benchmark (not a test): bench_segmentation [--kitti DIR] [--repeat N]. The top-level 'bench'
# target is created after tests/, so the dependency is attached at the end of configuration.
add_executable(bench_segmentation bench_segmentation.cpp synthetic_scene.cpp)
target_include_directories(bench_segmentation PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bench_segmentation PRIVATE segmap segmap_warnings)
set_target_properties(bench_segmentation PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
function(_segmap_attach_segmentation_bench)
  if(TARGET bench)
    add_dependencies(bench bench_segmentation)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL _segmap_attach_segmentation_bench)

# GCC 12 under the sanitizers (scripts/test.sh --sanitize) reports libstdc++'s own <regex> as
# maybe-uninitialized, a false positive of the instrumented code (the plain build has no such warning).
if(SEGMAP_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(test_segment_app.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
