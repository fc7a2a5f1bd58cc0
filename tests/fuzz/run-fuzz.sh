#!/usr/bin/env bash
# Builds the libFuzzer targets with clang in their own build dir and fuzzes both for a bounded
# time. The documented long run:
#   RDESIGN_FUZZ_SECONDS=3600 bash tests/fuzz/run-fuzz.sh            # an hour per target
# Default 60 s per target. BUILD_DIR defaults to build-fuzz next to the sources.
#   run-fuzz.sh --probe        exit 0 when clang++ can link libFuzzer, else 77 with the reason
#   run-fuzz.sh --build-only   configure and build the fuzzers, do not fuzz (scripts/run-tests.sh)
#   run-fuzz.sh --update       the same when BUILD_DIR already exists (the ctest fixture
#                              fuzz_libfuzzer_build), else exit 77 saying how to make it, so that
#                              a developer's ctest does not start a clang build unasked; with
#                              RDESIGN_FUZZ_REQUIRED=1 (CI) it builds in any case
# Exit 77 (SKIP) when clang or libFuzzer is missing. Crashing inputs land in
# BUILD_DIR/tests/fuzz/artifacts-*/; the grown corpora stay in BUILD_DIR/tests/fuzz/corpus-*/.
#
# The build is cut to what the fuzzers need: only the three targets (the request kinds'
# libraries, the IDL types and codec), -O1 with line tables only (symbolised stack traces, no
# full debug info), ASan + most of UBSan on every translation unit the fuzzers link (any of them
# can hold the bug) except the generated type objects (tests/fuzz/CMakeLists.txt). Measured
# times: docs/testing.md.
set -euo pipefail
MODE=${1:-fuzz}
SRC=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${BUILD_DIR:-$SRC/build-fuzz}
CLANGXX=${CLANGXX:-$(command -v clang++ || command -v clang++-14 || true)}
if [[ -z "$CLANGXX" ]]; then
  echo "SKIP: clang++ not installed (the libFuzzer run needs Debian's clang-14 and" \
    "libclang-rt-14-dev; scripts/install-deps.sh lists them)"
  exit 77
fi
probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' >"$probe/p.cc"
if ! "$CLANGXX" -fsanitize=fuzzer,address,undefined "$probe/p.cc" -o "$probe/p" 2>"$probe/err"; then
  echo "SKIP: $CLANGXX cannot link libFuzzer with ASan/UBSan (install libclang-rt-14-dev):"
  head -3 "$probe/err"
  exit 77
fi
[[ $MODE == --probe ]] && exit 0
if [[ $MODE == --update && ! -f $BUILD/CMakeCache.txt && ${RDESIGN_FUZZ_REQUIRED:-0} != 1 ]]; then
  echo "SKIP: no clang fuzz build in $BUILD; make it with"
  echo "  BUILD_DIR=$BUILD bash $SRC/tests/fuzz/run-fuzz.sh --build-only"
  echo "(scripts/run-tests.sh does), or set RDESIGN_FUZZ_REQUIRED=1 to let this test build it"
  exit 77
fi

# UBSan without vptr, alignment, null and object-size: those checks doubled the compile time of
# the Eigen-heavy files (polynomial.cc: 23 s -> 12 s of CPU without them) and cover what ASan
# (null dereferences, object bounds) already catches or nothing the request path does (dynamic
# casts, vector alignment); signed overflow, float-to-int overflow, shifts, bounds, enum/bool
# values stay on.
SAN="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize=vptr,alignment,null,object-size"
SAN="$SAN -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
# Configured every time (cheap) so that a build dir made with other flags is brought in line.
cmake -S "$SRC" -B "$BUILD" -DCMAKE_CXX_COMPILER="$CLANGXX" -DCMAKE_BUILD_TYPE=Fuzz \
  -DCMAKE_CXX_FLAGS_FUZZ="-O1 -gline-tables-only" -DCMAKE_CXX_FLAGS="$SAN" \
  -DRDESIGN_BUILD_FUZZERS=ON -DRDESIGN_BUILD_BENCHMARKS=OFF >"$probe/cmake.log" 2>&1 \
  || { cat "$probe/cmake.log"; exit 1; }
cmake --build "$BUILD" -j"${JOBS:-2}" --target json_request_fuzzer idl_request_fuzzer make_fuzz_seeds
[[ $MODE == --build-only || $MODE == --update ]] && exit 0

rc=0
for kind in json idl; do
  bash "$SRC/tests/fuzz/fuzz-once.sh" "$BUILD/tests/${kind}_request_fuzzer" "$kind" \
    "$BUILD/tests/make_fuzz_seeds" "$SRC" "$BUILD/tests/fuzz" || rc=1
done
exit $rc
