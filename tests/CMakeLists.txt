# Catch2 v2 tests, one folder per component. Each folder's CMakeLists.txt calls
# segmap_add_test(NAME SOURCES... [LIBS ...] [TEST_PROPERTIES prop value ...]).
include(Catch)

# Catch2's main is compiled once (it costs ~20 s) and shared by every test executable.
add_library(segmap_catch_main STATIC catch_main.cpp)
target_link_libraries(segmap_catch_main PUBLIC Catch2::Catch2)

add_library(segmap_test_support STATIC support/test_support.cpp)
target_include_directories(segmap_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(segmap_test_support PUBLIC segmap Catch2::Catch2 PRIVATE segmap_warnings)
target_compile_definitions(segmap_test_support PRIVATE SEGMAP_TEST_BIN_DIR="${CMAKE_BINARY_DIR}/bin")

function(segmap_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;TEST_PROPERTIES" ${ARGN})
  add_executable(${name} ${T_SOURCES} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE segmap_catch_main segmap_test_support segmap ${T_LIBS} segmap_warnings)
  target_compile_definitions(${name} PRIVATE
    SEGMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SEGMAP_BINARY_DIR="${CMAKE_BINARY_DIR}")
  catch_discover_tests(${name} PROPERTIES TIMEOUT 600 ${T_TEST_PROPERTIES})
endfunction()

file(GLOB _test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _test_dirs)
foreach(d ${_test_dirs})
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
