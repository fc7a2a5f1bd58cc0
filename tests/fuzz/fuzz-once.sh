#!/usr/bin/env bash
# One bounded libFuzzer run with the seed corpus. Usage:
#   fuzz-once.sh FUZZER json|idl MAKE_FUZZ_SEEDS SOURCE_DIR WORK_DIR
# RDESIGN_FUZZ_SECONDS (default 60) bounds the run. It fails when libFuzzer reports a crash, a
# leak (LeakSanitizer), a timeout (> 10 s for one input), an out-of-memory (> 2 GiB) or a UBSan
# finding, i.e. on a non-zero exit or on any file in WORK_DIR/artifacts-<kind>/ (the inputs stay
# there; an earlier run's artifacts are moved to artifacts-<kind>.previous/ first). It also fails
# when the run did not really fuzz (no "Done N runs" line, or fewer than 100 executions).
# Prints "fuzz-once: <kind> executions=N seconds=S exec_per_s=R corpus=C exit=E".
set -uo pipefail
FUZZER=$1 KIND=$2 MAKE_SEEDS=$3 SRC=$4 WORK=$5
SECONDS_BUDGET=${RDESIGN_FUZZ_SECONDS:-60}
SEEDS=$WORK/seeds-$KIND
CORPUS=$WORK/corpus-$KIND          # grows across runs (kept in the build dir)
ARTIFACTS=$WORK/artifacts-$KIND
LOG=$WORK/fuzz-$KIND.log
rm -rf "$SEEDS"
mkdir -p "$CORPUS" "$ARTIFACTS"
if [[ -n $(ls -A "$ARTIFACTS") ]]; then
  rm -rf "$ARTIFACTS.previous"
  mv "$ARTIFACTS" "$ARTIFACTS.previous"
  mkdir -p "$ARTIFACTS"
  echo "fuzz-once: an earlier run's artifacts moved to $ARTIFACTS.previous/"
fi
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
  -max_len=65536 -print_final_stats=1 -artifact_prefix="$ARTIFACTS/" \
  -error_exitcode=1 -timeout_exitcode=2 2>"$LOG"
rc=$?   # libFuzzer's default error exit code is 77, ctest's SKIP code: set to 1 above
execs=$(awk '/^stat::number_of_executed_units/ {print $2}' "$LOG")
rate=$(awk '/^stat::average_exec_per_sec/ {print $2}' "$LOG")
corpus=$(find "$CORPUS" -type f | wc -l)
echo "fuzz-once: $KIND executions=${execs:-0} seconds=$SECONDS_BUDGET exec_per_s=${rate:-0}" \
  "corpus=$corpus exit=$rc"
failed=0
if ((rc != 0)); then
  echo "fuzz-once: FAIL: libFuzzer exited with $rc"
  failed=1
fi
found=("$ARTIFACTS"/*)
if ((${#found[@]} > 0)); then
  echo "fuzz-once: FAIL: findings (crash/leak/timeout/oom) in $ARTIFACTS/:"
  ls -l "$ARTIFACTS"
  failed=1
fi
if ! grep -qE '^Done [0-9]+ runs in [0-9]+ second' "$LOG" || ((${execs:-0} < 100)); then
  echo "fuzz-once: FAIL: the run did not complete its time budget (executions=${execs:-0})"
  failed=1
fi
if ((failed)); then
  tail -60 "$LOG"
  exit 1
fi
exit 0
