# The browser viewer (docs/viewer.md).
# test_viewer: its writer (segmap_output) on synthetic scenes, and segmap-localize's --no-viewer and
# missing-page paths; always built.
segmap_add_test(test_viewer test_viewer_writer.cpp ${PROJECT_SOURCE_DIR}/tests/localization/synthetic_drive.cpp
  LIBS segmap_output segmap_app yaml-cpp TEST_PROPERTIES LABELS viewer)
target_include_directories(test_viewer PRIVATE ${PROJECT_SOURCE_DIR}/tests/localization)
add_dependencies(test_viewer segmap-localize)

# test_viewer_browser: the page in Debian's headless Chromium (software WebGL, SwiftShader), from file://.
# SEGMAP_VIEWER_TESTS: AUTO (default) builds it when a chromium binary and the viewer page (libjs-three) are
# there; ON insists (a warning when they are not); OFF never. scripts/install-deps.sh --viewer-tests installs
# chromium, and scripts/test.sh passes it, so CI runs these tests.
set(SEGMAP_VIEWER_TESTS AUTO CACHE STRING "Headless-browser tests of the viewer: AUTO, ON or OFF")
set_property(CACHE SEGMAP_VIEWER_TESTS PROPERTY STRINGS AUTO ON OFF)
find_program(SEGMAP_CHROMIUM NAMES chromium chromium-headless-shell chromium-browser
             DOC "Chromium for the viewer's headless-browser tests")
get_property(_viewer_page GLOBAL PROPERTY SEGMAP_VIEWER_PAGE)
if(NOT SEGMAP_VIEWER_TESTS STREQUAL "OFF")
  if(SEGMAP_CHROMIUM AND _viewer_page)
    message(STATUS "Viewer browser tests: ${SEGMAP_CHROMIUM}")
    segmap_add_test(test_viewer_browser test_viewer_browser.cpp
      ${PROJECT_SOURCE_DIR}/tests/localization/synthetic_drive.cpp
      LIBS segmap_output segmap_app yaml-cpp TEST_PROPERTIES LABELS viewer)
    target_include_directories(test_viewer_browser PRIVATE ${PROJECT_SOURCE_DIR}/tests/localization)
    target_compile_definitions(test_viewer_browser PRIVATE SEGMAP_CHROMIUM="${SEGMAP_CHROMIUM}"
                                                           SEGMAP_VIEWER_PAGE="${_viewer_page}")
    add_dependencies(test_viewer_browser segmap-localize segmap_viewer_page)
  elseif(SEGMAP_VIEWER_TESTS STREQUAL "ON")
    message(WARNING "SEGMAP_VIEWER_TESTS=ON but chromium (${SEGMAP_CHROMIUM}) or the viewer page (libjs-three) is "
                    "missing: the viewer's browser tests are not built (scripts/install-deps.sh --viewer-tests)")
  else()
    message(STATUS "Viewer browser tests: off (no chromium or no libjs-three; scripts/install-deps.sh --viewer-tests "
                   "installs them)")
  endif()
endif()

# Benchmark (not a test; part of 'bench'): the writer on a real run's exported map (docs/viewer.md).
add_executable(bench_viewer bench_viewer.cpp)
target_link_libraries(bench_viewer PRIVATE segmap_output segmap_app CLI11::CLI11 segmap_warnings)
set_target_properties(bench_viewer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
function(_segmap_attach_viewer_bench)
  if(TARGET bench)
    add_dependencies(bench bench_viewer)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL _segmap_attach_viewer_bench)
