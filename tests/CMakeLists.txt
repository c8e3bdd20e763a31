# Catch2 v2 tests, one folder per component. Each folder's CMakeLists.txt calls
# segmap_add_test(NAME SOURCES... [LIBS ...] [TEST_PROPERTIES prop value ...]).
include(Catch)

# Catch2's main is compiled once (it is slow to compile) and shared by every test executable.
add_library(segmap_catch_main STATIC catch_main.cpp)
target_link_libraries(segmap_catch_main PUBLIC Catch2::Catch2)

add_library(segmap_test_support STATIC support/test_support.cpp)
target_include_directories(segmap_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(segmap_test_support PUBLIC segmap Catch2::Catch2 PRIVATE segmap_warnings)
target_compile_definitions(segmap_test_support PRIVATE SEGMAP_TEST_BIN_DIR="${CMAKE_BINARY_DIR}/bin")

# The CI-sized sanitizer run (`scripts/test.sh --sanitize --ci`, which .ci/run calls): these
# test executables carry the label `sanitize-ci`, and the target `sanitize-ci` builds them with the programs
# they run. Chosen by compile cost under ASan + UBSan on 2 cores: the readers (KITTI, YAML configs, HDF5
# datasets), descriptor retrieval and geometric verification, preprocessing, segmentation and evaluation
# build in a fraction of the sanitized suite's time and run quickly. Localization (its test executable
# alone is a large part of the sanitized build), the simulator and the programs' end-to-end tests run in the
# whole sanitized suite, `scripts/test.sh --sanitize` (docs/architecture.md, "Sanitizers").
set(SEGMAP_SANITIZE_CI_TESTS test_io test_config test_dataset test_recognition test_description_preprocessing
    test_segmentation test_mapping test_evaluation test_cloud_export)
add_custom_target(sanitize-ci)

# Labels: every Catch test case is `unit`, or `e2e` when it runs a program or a script (its tags hold [e2e]);
# `ctest -L unit` is the quick inner loop. The test executables of SEGMAP_SANITIZE_CI_TESTS add `sanitize-ci`.
# The labels are set by a CTest include file after Catch's discovery (its PROPERTIES cannot carry a list).
function(segmap_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;TEST_PROPERTIES" ${ARGN})
  set(extra_label "")  # appended to unit / e2e in the labels file, where a quoted ";" separates labels
  if(name IN_LIST SEGMAP_SANITIZE_CI_TESTS)
    string(APPEND extra_label ";sanitize-ci")
    add_dependencies(sanitize-ci ${name})
  endif()
  list(FIND T_TEST_PROPERTIES LABELS at)
  if(at GREATER -1)  # a caller's LABELS x: kept beside unit / e2e
    math(EXPR value_at "${at} + 1")
    list(GET T_TEST_PROPERTIES ${value_at} label)
    list(REMOVE_AT T_TEST_PROPERTIES ${value_at} ${at})
    string(APPEND extra_label ";${label}")
  endif()
  add_executable(${name} ${T_SOURCES} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE segmap_catch_main segmap_test_support segmap ${T_LIBS} segmap_warnings)
  target_compile_definitions(${name} PRIVATE
    SEGMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SEGMAP_BINARY_DIR="${CMAKE_BINARY_DIR}")
  catch_discover_tests(${name} TEST_SPEC "~[e2e]" TEST_LIST ${name}_UNIT_TESTS PROPERTIES TIMEOUT 600 ${T_TEST_PROPERTIES})
  catch_discover_tests(${name} TEST_SPEC "[e2e]" TEST_LIST ${name}_E2E_TESTS PROPERTIES TIMEOUT 600 ${T_TEST_PROPERTIES})
  set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  file(WRITE ${labels_file}
    "foreach(t IN LISTS ${name}_UNIT_TESTS)\n  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"unit${extra_label}\")\nendforeach()\n"
    "foreach(t IN LISTS ${name}_E2E_TESTS)\n  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"e2e${extra_label}\")\nendforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
endfunction()

file(GLOB _test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _test_dirs)
foreach(d ${_test_dirs})
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
