#!/usr/bin/env bash
# The README's test command: install dependencies, build, run the whole test suite.
# Real-KITTI tests run when SEGMAP_KITTI_FIXTURES points at the fixture folder
# (.ci/run sets it to ../shared/kitti) and skip with a message otherwise.
# Then every fuzz target runs a fixed budget under libFuzzer, ASan and UBSan (scripts/fuzz.sh all --ci,
# with its own clang build; skipped with ctest arguments or SEGMAP_TEST_FUZZ=0).
#
#   scripts/test.sh [CTEST ARGS]       the suite (and the fuzz stage when no CTEST ARGS are given)
#   scripts/test.sh --sanitize [...]   the suite built with ASan + UBSan (-O1) in build-asan/, without trainer/
#                                      (LibTorch is not instrumented, and its training tests under ASan
#                                      take hours on 2 cores); leaks are not reported (detect_leaks=0:
#                                      HDF5's and yaml-cpp's process-lifetime allocations)
#   scripts/test.sh --sanitize --ci    the CI-sized part of it: only the tests labelled sanitize-ci and what
#                                      they need (tests/CMakeLists.txt says which and why); .ci/run calls it
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_ARGS=()
SELECT=()
if [ "${1:-}" = --sanitize ]; then
  shift
  export SEGMAP_BUILD_DIR=${SEGMAP_BUILD_DIR:-build-asan} SEGMAP_TEST_FUZZ=0
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  BUILD_ARGS=(-DSEGMAP_SANITIZE=ON -DSEGMAP_BUILD_TRAINER=OFF -DSEGMAP_BUILD_BENCH=OFF)
  if [ "${1:-}" = --ci ]; then
    shift
    export SEGMAP_BUILD_TARGET=sanitize-ci
    SELECT=(-L sanitize-ci)
  fi
fi
# With Chromium (the browser viewer's headless tests, tests/viewer) and ROS 1 (bags, segmap_node: tests/rosbag,
# tests/ros), which the build then requires, so that a missing package fails here instead of skipping those tests.
scripts/install-deps.sh --viewer-tests --ros
# The Python module is required too (not in the sanitized build, which cannot load into Python).
[ ${#BUILD_ARGS[@]} -eq 0 ] && BUILD_ARGS=(-DSEGMAP_REQUIRE_PYTHON=ON)
scripts/build.sh -DSEGMAP_REQUIRE_ROS=ON "${BUILD_ARGS[@]}"
(cd "${SEGMAP_BUILD_DIR:-build}" && ctest --output-on-failure -j "$(nproc)" "${SELECT[@]}" "$@")
if [ $# -eq 0 ] && [ "${SEGMAP_TEST_FUZZ:-1}" != 0 ]; then  # not with a ctest selection
  scripts/fuzz.sh all --ci
fi
