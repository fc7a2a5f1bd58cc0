#!/usr/bin/env bash
# The whole test suite from a fresh Debian 12 machine: install what is missing, build, ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
# Tests that SIGKILL Fast DDS processes leave shared-memory segments behind; clear the orphaned
# ones (only segments no live process holds) so runs do not inherit them.
if command -v fastdds >/dev/null; then timeout 120 fastdds shm clean >/dev/null 2>&1 || true; fi
cd "${RDESIGN_BUILD_DIR:-build}"
ctest --output-on-failure -j "${RDESIGN_TEST_JOBS:-2}" --timeout 600 "$@"
