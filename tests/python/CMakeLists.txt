# The segmap Python module's pytest suite (docs/python.md): one CTest test per file, run with the build
# tree's module (PYTHONPATH) against the C++ programs of this build on the tiny simulated drive and its
# dataset (the sim_tiny and dataset_tiny fixtures). test_quick_demo.py runs after demo_quick, on its output.
if(NOT TARGET segmap_python OR NOT TARGET segmap-train OR NOT TARGET segmap-simulate OR NOT TARGET segmap-dataset)
  return()
endif()
set(_py_env
  PYTHONPATH=${CMAKE_BINARY_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}
  SEGMAP_BIN_DIR=${CMAKE_BINARY_DIR}/bin
  SEGMAP_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  SEGMAP_SIM_TINY=${CMAKE_BINARY_DIR}/test-data/sim-tiny
  SEGMAP_DATASET_TINY=${CMAKE_BINARY_DIR}/test-data/tiny.h5
  SEGMAP_QUICK_DEMO_OUT=${CMAKE_BINARY_DIR}/tests/demo/demo-out)
file(GLOB _py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(t ${_py_tests})
  get_filename_component(name ${t} NAME_WE)
  add_test(NAME python_${name}
    COMMAND ${CMAKE_COMMAND} -E env ${_py_env}
      ${SEGMAP_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider -rs ${t})
  if(name STREQUAL "test_quick_demo")
    set_tests_properties(python_${name} PROPERTIES FIXTURES_REQUIRED demo_quick_out TIMEOUT 600 LABELS "e2e;python")
  else()
    set_tests_properties(python_${name} PROPERTIES FIXTURES_REQUIRED "sim_tiny;dataset_tiny" TIMEOUT 900
                                                   LABELS "e2e;python")
  endif()
endforeach()
