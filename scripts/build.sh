#!/usr/bin/env bash
# Configures and builds rdesign into build/ (binaries in build/bin/).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${RDESIGN_BUILD_DIR:-build}
JOBS=${RDESIGN_JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=${RDESIGN_BUILD_TYPE:-RelWithDebInfo} >"$BUILD_DIR.cmake.log" 2>&1 \
  || { cat "$BUILD_DIR.cmake.log"; exit 1; }
cmake --build "$BUILD_DIR" -j "$JOBS"
