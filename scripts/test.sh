#!/usr/bin/env bash
# The README's test command: install dependencies, build, run the whole test suite.
# Real-KITTI tests run when SEGMAP_KITTI_FIXTURES points at the fixture folder
# (.ci/run sets it to ../shared/kitti) and skip with a message otherwise.
# Then every fuzz target runs a fixed budget under libFuzzer, ASan and UBSan (scripts/fuzz.sh all --ci,
# about 4 minutes with its clang build; skipped with ctest arguments or SEGMAP_TEST_FUZZ=0).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
(cd "${SEGMAP_BUILD_DIR:-build}" && ctest --output-on-failure -j "$(nproc)" "$@")
if [ $# -eq 0 ] && [ "${SEGMAP_TEST_FUZZ:-1}" != 0 ]; then  # not with a ctest selection
  scripts/fuzz.sh all --ci
fi
