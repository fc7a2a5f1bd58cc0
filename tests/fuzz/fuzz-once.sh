#!/usr/bin/env bash
# One bounded libFuzzer run with the seed corpus. Usage:
#   fuzz-once.sh FUZZER json|idl MAKE_FUZZ_SEEDS SOURCE_DIR WORK_DIR
# RDESIGN_FUZZ_SECONDS (default 30) bounds the run; a crash, leak, timeout (>10 s per input) or
# out-of-memory (>2 GiB) fails it and leaves the input in WORK_DIR/artifacts-<kind>/.
# Prints the executions done as "fuzz-once: <kind> executions=N".
set -uo pipefail
FUZZER=$1 KIND=$2 MAKE_SEEDS=$3 SRC=$4 WORK=$5
SECONDS_BUDGET=${RDESIGN_FUZZ_SECONDS:-30}
SEEDS=$WORK/seeds-$KIND
CORPUS=$WORK/corpus-$KIND          # grows across runs (kept in the build dir)
ARTIFACTS=$WORK/artifacts-$KIND
rm -rf "$SEEDS"
mkdir -p "$CORPUS" "$ARTIFACTS"
shopt -s nullglob
examples=("$SRC"/examples/*.request.json)
if ((${#examples[@]} > 0)); then "$MAKE_SEEDS" "$SEEDS" "${examples[@]}" >/dev/null || exit 1; fi
mkdir -p "$SEEDS/$KIND"
dict=()
[[ $KIND == json ]] && dict=(-dict="$SRC/tests/fuzz/json.dict")
ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1} \
UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
  "$FUZZER" "$CORPUS" "$SEEDS/$KIND" "$SRC/tests/fuzz/corpus/$KIND" "${dict[@]}" \
  -max_total_time="$SECONDS_BUDGET" -timeout=10 -rss_limit_mb=2048 -detect_leaks=1 \
  -max_len=65536 -print_final_stats=1 -artifact_prefix="$ARTIFACTS/" 2>"$WORK/fuzz-$KIND.log"
rc=$?
execs=$(grep -E '^stat::number_of_executed_units' "$WORK/fuzz-$KIND.log" | awk '{print $2}')
echo "fuzz-once: $KIND executions=${execs:-0} seconds=$SECONDS_BUDGET exit=$rc"
if ((rc != 0)); then
  tail -60 "$WORK/fuzz-$KIND.log"
  ls -l "$ARTIFACTS"
fi
exit $rc
