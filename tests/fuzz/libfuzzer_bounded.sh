#!/usr/bin/env bash
# ctest fuzz_<kind>_requests_libfuzzer_bounded: one bounded libFuzzer run (fuzz-once.sh, default
# 60 s, RDESIGN_FUZZ_SECONDS overrides) of the clang-built fuzzer. Usage:
#   libfuzzer_bounded.sh json|idl FUZZ_TESTS_BIN_DIR SOURCE_DIR WORK_DIR
# Exit 77 (SKIP) with the reason when clang or libFuzzer is missing or the clang fuzz build was
# never made, unless RDESIGN_FUZZ_REQUIRED=1 (scripts/run-tests.sh, i.e. CI): then it fails, so
# that CI cannot pass without having fuzzed.
set -uo pipefail
KIND=$1 TBIN=$2 SRC=$3 WORK=$4
HERE=$(cd "$(dirname "$0")" && pwd)
FUZZER=$TBIN/${KIND}_request_fuzzer
SEEDS=$TBIN/make_fuzz_seeds
probe=$(bash "$HERE/run-fuzz.sh" --probe)
probe_rc=$?
if ((probe_rc != 0)); then
  echo "$probe"
  if [[ ${RDESIGN_FUZZ_REQUIRED:-0} == 1 ]]; then
    echo "FAIL: RDESIGN_FUZZ_REQUIRED=1 but libFuzzer cannot be used here"
    exit 1
  fi
  exit 77
fi
if [[ ! -x $FUZZER || ! -x $SEEDS ]]; then
  echo "$FUZZER or $SEEDS is not built; make the clang fuzz build with"
  echo "  BUILD_DIR=${TBIN%/tests} bash $SRC/tests/fuzz/run-fuzz.sh --build-only"
  echo "(scripts/run-tests.sh does; the fixture test fuzz_libfuzzer_build keeps it up to date)"
  if [[ ${RDESIGN_FUZZ_REQUIRED:-0} == 1 ]]; then
    echo "FAIL: RDESIGN_FUZZ_REQUIRED=1 and the fuzzer is missing"
    exit 1
  fi
  echo "SKIP: the libFuzzer run needs that build"
  exit 77
fi
mkdir -p "$WORK"
exec bash "$HERE/fuzz-once.sh" "$FUZZER" "$KIND" "$SEEDS" "$SRC" "$WORK"
