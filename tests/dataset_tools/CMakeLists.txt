if(TARGET segmap_dataset_tools)
  segmap_add_test(test_dataset_tools test_convex_polytope.cpp test_ground_truth.cpp LIBS segmap_dataset_tools)
  if(TARGET segmap-simulate)
    # The tiny simulated drive, written once per test run (a CTest fixture) and shared by the
    # tests that need it: at half the azimuth resolution, segments are voxelized at 0.1 m anyway.
    set(SEGMAP_SIM_TINY ${CMAKE_BINARY_DIR}/test-data/sim-tiny)
    add_test(NAME simulate_tiny_fixture
      COMMAND ${CMAKE_COMMAND} -E env $<TARGET_FILE:segmap-simulate>
        --config ${PROJECT_SOURCE_DIR}/configs/sim/tiny.yaml --set sensor.azimuth_steps=1000
        --out ${SEGMAP_SIM_TINY})
    set_tests_properties(simulate_tiny_fixture PROPERTIES FIXTURES_SETUP sim_tiny TIMEOUT 600 LABELS e2e)
    segmap_add_test(test_extraction test_extraction.cpp LIBS segmap_dataset_tools
      TEST_PROPERTIES FIXTURES_REQUIRED sim_tiny)
    target_compile_definitions(test_extraction PRIVATE SEGMAP_SIM_TINY="${SEGMAP_SIM_TINY}")
  endif()
endif()

# The tiny drive's dataset, extracted once per test run (needs the sim_tiny fixture).
if(TARGET segmap-dataset AND TARGET segmap-simulate)
  set(SEGMAP_DATASET_TINY ${CMAKE_BINARY_DIR}/test-data/tiny.h5 CACHE INTERNAL "")
  add_test(NAME dataset_tiny_fixture
    COMMAND $<TARGET_FILE:segmap-dataset> extract --kitti ${CMAKE_BINARY_DIR}/test-data/sim-tiny
      --sequences 00 --config ${PROJECT_SOURCE_DIR}/configs/dataset/sim.yaml --out ${SEGMAP_DATASET_TINY})
  set_tests_properties(dataset_tiny_fixture PROPERTIES FIXTURES_SETUP dataset_tiny FIXTURES_REQUIRED sim_tiny LABELS e2e
                                                       TIMEOUT 600)
endif()
if(TARGET segmap-dataset AND TARGET segmap-simulate)
  add_test(NAME dataset_readable_with_h5py
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/read_with_h5py.py ${SEGMAP_DATASET_TINY})
  set_tests_properties(dataset_readable_with_h5py PROPERTIES FIXTURES_REQUIRED dataset_tiny LABELS e2e)
endif()
if(TARGET segmap-dataset AND TARGET segmap-simulate)
  segmap_add_test(test_dataset_app test_dataset_app.cpp LIBS hdf5::hdf5_cpp hdf5::hdf5
    TEST_PROPERTIES FIXTURES_REQUIRED dataset_tiny)
  target_compile_definitions(test_dataset_app PRIVATE SEGMAP_DATASET_TINY="${SEGMAP_DATASET_TINY}")
  add_dependencies(test_dataset_app segmap-dataset)
endif()
