#!/usr/bin/env bash
# The README's test command: install dependencies, build, run the whole test suite.
# Real-KITTI tests run when SEGMAP_KITTI_FIXTURES points at the fixture folder
# (.ci/run sets it to ../shared/kitti) and skip with a message otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
cd "${SEGMAP_BUILD_DIR:-build}"
ctest --output-on-failure -j "$(nproc)" "$@"
