#!/usr/bin/env bash
# Builds the libFuzzer targets with clang in their own build dir and fuzzes both for a bounded
# time. The documented long run:
#   RDESIGN_FUZZ_SECONDS=3600 bash tests/fuzz/run-fuzz.sh            # an hour per target
# Default 30 s per target. BUILD_DIR defaults to build-fuzz next to the sources. Exit 77 (SKIP)
# when clang or libFuzzer is missing. Crashing inputs land in BUILD_DIR/tests/fuzz/artifacts-*/;
# the grown corpora stay in BUILD_DIR/tests/fuzz/corpus-*/ for the next run.
set -euo pipefail
SRC=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${BUILD_DIR:-$SRC/build-fuzz}
CLANGXX=${CLANGXX:-$(command -v clang++ || true)}
if [[ -z "$CLANGXX" ]]; then echo "SKIP: clang++ not installed"; exit 77; fi
probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' >"$probe/p.cc"
if ! "$CLANGXX" -fsanitize=fuzzer,address "$probe/p.cc" -o "$probe/p" 2>/dev/null; then
  echo "SKIP: clang cannot link libFuzzer (install libclang-rt-14-dev)"
  exit 77
fi
SAN="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
if [[ ! -f "$BUILD/CMakeCache.txt" ]]; then
  cmake -S "$SRC" -B "$BUILD" -DCMAKE_CXX_COMPILER="$CLANGXX" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS="$SAN" -DRDESIGN_BUILD_FUZZERS=ON -DRDESIGN_BUILD_BENCHMARKS=OFF >/dev/null
fi
cmake --build "$BUILD" -j"${JOBS:-2}" --target json_request_fuzzer idl_request_fuzzer make_fuzz_seeds
rc=0
for kind in json idl; do
  bash "$SRC/tests/fuzz/fuzz-once.sh" "$BUILD/tests/${kind}_request_fuzzer" "$kind" \
    "$BUILD/tests/make_fuzz_seeds" "$SRC" "$BUILD/tests/fuzz" || rc=1
done
exit $rc
