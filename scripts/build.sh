#!/usr/bin/env bash
# Configures and builds segmap (Release, warnings as errors on our code) in
# ${SEGMAP_BUILD_DIR:-build}: every target, or only ${SEGMAP_BUILD_TARGET} when set. Used by demo.sh and test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${SEGMAP_BUILD_DIR:-build}
GEN=()
command -v ninja >/dev/null && [ ! -f "$BUILD_DIR/Makefile" ] && GEN=(-G Ninja)
cmake -S . -B "$BUILD_DIR" "${GEN[@]}" -DCMAKE_BUILD_TYPE=Release -DSEGMAP_WERROR=ON "$@" >"$BUILD_DIR.configure.log" 2>&1 || {
  cat "$BUILD_DIR.configure.log" >&2; echo "build: cmake configure failed" >&2; exit 1; }
cmake --build "$BUILD_DIR" -j "$(nproc)" ${SEGMAP_BUILD_TARGET:+--target "$SEGMAP_BUILD_TARGET"}
