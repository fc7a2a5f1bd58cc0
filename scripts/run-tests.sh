#!/usr/bin/env bash
# The whole test suite from a fresh Debian 12 machine: install what is missing, build, ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
cd "${RDESIGN_BUILD_DIR:-build}"
ctest --output-on-failure -j "${RDESIGN_TEST_JOBS:-2}" --timeout 600 "$@"
