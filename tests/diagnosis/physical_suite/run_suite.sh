#!/usr/bin/env bash
# Generates the physical blind suite, diagnoses every case with the rdesign CLI (two at a
# time; a case whose diagnosis fails is recorded in results/caseNNN.failed, never dropped)
# and scores it.
#   run_suite.sh BUILD_DIR SEED DIR [CASES] [--report-only] [--suite NAME]
# Physical suite: seed 1 is for tuning; 20261217 to 20261222 were frozen runs, each made
# once (README.md beside this script names the next one before its round of tuning). --suite runs another suite with
# the same generate / score commands (timeseries_suite, the time-domain one, whose own frozen
# seed is also 20261218: tests/diagnosis/timeseries_suite/README.md).
set -euo pipefail

if [[ $# -lt 3 ]]; then
  echo "usage: $0 BUILD_DIR SEED DIR [CASES] [--report-only] [--suite NAME]" >&2
  exit 2
fi
build=$1 seed=$2 dir=$3
shift 3
cases=312
score_flags=()
suite_name=physical_suite
while [[ $# -gt 0 ]]; do
  arg=$1
  shift
  case $arg in
    --report-only) score_flags+=(--report-only) ;;
    --suite) [[ $# -gt 0 ]] || { echo "$0: --suite needs a name" >&2; exit 2; }; suite_name=$1; shift ;;
    *[!0-9]*|'') echo "$0: CASES must be a positive integer (got '$arg')" >&2; exit 2 ;;
    *) cases=$arg ;;
  esac
done
suite=$build/bin/$suite_name
rdesign=$build/bin/rdesign
for exe in "$suite" "$rdesign"; do
  [[ -x $exe ]] || { echo "$0: $exe not built" >&2; exit 2; }
done

rm -rf "$dir"
mkdir -p "$dir/results"
"$suite" generate --seed "$seed" --cases "$cases" --dir "$dir"

diagnose_one() {  # $1 = request file
  local stem
  stem=$(basename "$1" .request.json)
  if ! "$RDESIGN" diagnose "$1" --local --no-artifacts --output "$RESULTS/$stem.result.json" \
       > "$RESULTS/$stem.log" 2>&1; then
    mv "$RESULTS/$stem.log" "$RESULTS/$stem.failed"
    rm -f "$RESULTS/$stem.result.json"
  else
    rm -f "$RESULTS/$stem.log"
  fi
}
export -f diagnose_one
export RDESIGN=$rdesign RESULTS=$dir/results
find "$dir/cases" -name 'case*.request.json' -print0 | sort -z |
  xargs -0 -n 1 -P 2 bash -c 'diagnose_one "$0"'

failed=$(find "$dir/results" -name '*.failed' | wc -l)
echo "diagnosed $cases cases ($failed failed)"
"$suite" score --dir "$dir" "${score_flags[@]}"
