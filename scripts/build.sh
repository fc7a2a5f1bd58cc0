#!/usr/bin/env bash
# Configures and builds rdesign into build/ (binaries in build/bin/).
#   build.sh [TARGET...]   only the named targets (and what they need); all without any
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${RDESIGN_BUILD_DIR:-build}
JOBS=${RDESIGN_JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=${RDESIGN_BUILD_TYPE:-RelWithDebInfo} >"$BUILD_DIR.cmake.log" 2>&1 \
  || { cat "$BUILD_DIR.cmake.log"; exit 1; }
targets=()
for target in "$@"; do targets+=(--target "$target"); done
cmake --build "$BUILD_DIR" -j "$JOBS" "${targets[@]}"
