# libsegmap installs as a CMake package: install the build tree into a temporary
# prefix, then configure, build and run a tiny consumer project against it; and, when the Python module
# is built, import it from the prefix (its RPATH finds the installed libraries).
add_test(NAME install_and_find_package
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${CMAKE_BINARY_DIR}
    -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-test
    -DGENERATOR=${CMAKE_GENERATOR}
    -DSANITIZE=${SEGMAP_SANITIZE}
    "-DPYTHON=$<$<TARGET_EXISTS:segmap_python>:${SEGMAP_PYTHON_EXECUTABLE}>"
    -DPYTHON_DIR=${SEGMAP_PYTHON_INSTALL_DIR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 300 LABELS e2e)
