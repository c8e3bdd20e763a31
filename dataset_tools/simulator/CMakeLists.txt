# segmap_simulator: the LiDAR simulator library (Embree ray casting), segmap-simulate,
# segmap-scan-stats (realism figures for real and simulated scans) and the benchmark.

file(GLOB SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(segmap_simulator STATIC ${SIM_SOURCES})
target_include_directories(segmap_simulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(segmap_simulator PUBLIC segmap PRIVATE embree Threads::Threads segmap_warnings)

segmap_add_app(segmap-simulate apps/simulate.cpp)
target_link_libraries(segmap-simulate PRIVATE segmap_simulator)
segmap_add_app(segmap-scan-stats apps/scan_stats.cpp)
target_link_libraries(segmap-scan-stats PRIVATE segmap_simulator)

if(SEGMAP_BUILD_BENCH)
  add_executable(segmap-sim-bench bench/sim_bench.cpp)
  target_link_libraries(segmap-sim-bench PRIVATE segmap_simulator segmap_app segmap_warnings)
  target_compile_definitions(segmap-sim-bench PRIVATE SEGMAP_SIM_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/configs/sim/town-loops.yaml")
  set_target_properties(segmap-sim-bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  # The top-level 'bench' target is created after the components; attach once it exists.
  if(TARGET bench)
    add_dependencies(bench segmap-sim-bench)
  else()
    cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL add_dependencies bench segmap-sim-bench)
  endif()
endif()
