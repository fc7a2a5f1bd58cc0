#!/usr/bin/env bash
# The whole test suite from a fresh Debian 12 machine: install what is missing, build, ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
BUILD_DIR=${RDESIGN_BUILD_DIR:-build}
[[ $BUILD_DIR == /* ]] || BUILD_DIR=$PWD/$BUILD_DIR
# The bounded libFuzzer runs (ctest fuzz_json_requests_libfuzzer_bounded and
# fuzz_idl_requests_libfuzzer_bounded) need the fuzz targets built with clang, in a second build
# dir next to the main one (tests/fuzz/run-fuzz.sh: only those targets, -O1, ASan+UBSan). Here
# clang is installed, so a fuzz test that cannot run is a failure, not a skip.
BUILD_DIR=$BUILD_DIR-fuzz JOBS=${RDESIGN_JOBS:-$(nproc)} bash tests/fuzz/run-fuzz.sh --build-only
export RDESIGN_FUZZ_REQUIRED=1
# The report test loads pages in headless Chromium (installed above): it must not skip here.
export RDESIGN_BROWSER_REQUIRED=1
# Likewise CycloneDDS is installed, so a cyclone_interop_test that was not built fails.
export RDESIGN_CYCLONE_REQUIRED=1
# Tests that SIGKILL Fast DDS processes leave shared-memory segments behind; clear the orphaned
# ones (only segments no live process holds) so runs do not inherit them.
if command -v fastdds >/dev/null; then timeout 120 fastdds shm clean >/dev/null 2>&1 || true; fi
cd "$BUILD_DIR"
ctest --output-on-failure -j "${RDESIGN_TEST_JOBS:-2}" --timeout 600 "$@"
