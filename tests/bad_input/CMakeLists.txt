# The bad-input corpus: every program against broken copies of the tiny drive and dataset.
if(TARGET segmap-dataset AND TARGET segmap-simulate AND TARGET segmap-eval)
  segmap_add_test(test_bad_input test_bad_input.cpp
    TEST_PROPERTIES FIXTURES_REQUIRED dataset_tiny TIMEOUT 900)  # dataset_tiny requires sim_tiny
  target_compile_definitions(test_bad_input PRIVATE SEGMAP_SIM_TINY="${CMAKE_BINARY_DIR}/test-data/sim-tiny"
                                                    SEGMAP_DATASET_TINY="${CMAKE_BINARY_DIR}/test-data/tiny.h5")
  add_dependencies(test_bad_input segmap-dataset segmap-simulate segmap-eval segmap-localize segmap-kitti-info
                   segmap-segment segmap-convert)
  if(TARGET segmap-train)  # not in the sanitizer build (scripts/test.sh --sanitize)
    add_dependencies(test_bad_input segmap-train)
    target_compile_definitions(test_bad_input PRIVATE SEGMAP_HAVE_TRAIN=1)
  endif()
endif()

# The generated bad-input matrix: mutations of small valid inputs through every program that reads them.
if(TARGET segmap-dataset AND TARGET segmap-localize)
  segmap_add_test(test_bad_input_matrix test_bad_input_matrix.cpp LIBS segmap_app
    TEST_PROPERTIES FIXTURES_REQUIRED dataset_tiny TIMEOUT 1200)  # dataset_tiny requires sim_tiny
  target_compile_definitions(test_bad_input_matrix PRIVATE SEGMAP_SIM_TINY="${CMAKE_BINARY_DIR}/test-data/sim-tiny"
                                                           SEGMAP_DATASET_TINY="${CMAKE_BINARY_DIR}/test-data/tiny.h5")
  add_dependencies(test_bad_input_matrix segmap-dataset segmap-simulate segmap-eval segmap-localize segmap-kitti-info
                   segmap-segment segmap-convert segmap-odometry segmap-map)
endif()
