#!/usr/bin/env bash
# rdesign-load's request mix, as a user writes it: a request naming a data file is sent with the
# file's bytes embedded (rdesignd, started without --data-dir, reads no file and would refuse the
# reference), and its result equals the --local one; a bad mix entry (weight, missing file, a
# data file that is not there) and a wrong option value are refused before anything is sent,
# naming what is wrong, with exit 2 and no crash. One host, own DDS domain.
# Usage: load_mix_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
BIN=$1 SRC=$2
DAEMON=$BIN/rdesignd LOAD=$BIN/rdesign-load CLI=$BIN/rdesign
source "$(dirname "$0")/../lib/checks.sh"
checks_require_executables "$DAEMON" "$LOAD" "$CLI"
checks_local_work
export RDESIGN_DOMAIN=$((90 + $$ % 60))
REQUEST=$SRC/examples/diagnose_quanser_flexlink.request.json
grep -q '"file"' "$REQUEST" || { echo "FAIL: $REQUEST no longer names a data file"; exit 1; }
cd "$SRC" || exit 1   # the example's data path is relative to the source tree

"$DAEMON" --instance-id mix --workers 1 --log-level warn >"$WORK/daemon.log" 2>&1 &
DAEMON_PID=$!
"$LOAD" --clients 1 --requests 2 --timeout 120 --verify --request "diagnose=$REQUEST" \
  --output "$WORK/load.json" >/dev/null 2>"$WORK/load.err"
rc=$?
if [[ $rc -eq 0 && $(jq -r .ok "$WORK/load.json") == 2 ]]; then
  ok "a request naming a data file was embedded and answered 2/2 (equal results) by an rdesignd without --data-dir"
else
  bad "embedded mix: exit $rc $(jq -c '{ok, errors, lost, duplicated, mismatched_results}' "$WORK/load.json" 2>/dev/null) $(tail -2 "$WORK/load.err")"
fi
# The same request through the CLI, remote and local, for the control: remote equals local.
"$CLI" diagnose "$REQUEST" --no-artifacts --no-progress --output "$WORK/remote.json" >/dev/null 2>&1
"$CLI" diagnose "$REQUEST" --local --no-artifacts --output "$WORK/local.json" >/dev/null 2>&1
strip() { jq -S 'walk(if type == "object" then del(.timing_ms) else . end)' "$1"; }
if [[ -s $WORK/remote.json ]] && diff <(strip "$WORK/remote.json") <(strip "$WORK/local.json") >/dev/null; then
  ok "the remote result equals --local"
else
  bad "remote and --local results differ or are missing"
fi

refused() {  # name expected-text mix-entry [option...]
  local name=$1 expected=$2 entry=$3 out
  shift 3
  out=$("$LOAD" --clients 1 --requests 1 --request "$entry" "$@" 2>&1 >/dev/null)
  local code=$?
  if [[ $code -eq 2 ]] && grep -q -- "$expected" <<<"$out"; then
    ok "$name refused (exit 2): $(head -1 <<<"$out" | cut -c1-160)"
  else
    bad "$name: exit $code, '$(head -1 <<<"$out")'"
  fi
}
refused "a weight that is not a number" "finite number > 0, got 'x'" "diagnose=$REQUEST@x"
refused "a zero weight" "finite number > 0, got '0'" "diagnose=$REQUEST@0"
refused "a missing request file" "nonexistent" "diagnose=$WORK/nonexistent.json"
jq '.measured.file = "/nonexistent/data.csv"' "$REQUEST" >"$WORK/bad_file.json" 2>/dev/null \
  || jq '.' "$REQUEST" >"$WORK/bad_file.json"
if grep -q '/nonexistent/data.csv' "$WORK/bad_file.json"; then
  refused "a data file that is not there" '\$.measured.file' "diagnose=$WORK/bad_file.json"
  # Wrong before its data file is read: the first error, the one --local reports.
  jq '.unexpected_key = 1' "$WORK/bad_file.json" >"$WORK/bad_key_and_file.json"
  local_error=$("$CLI" diagnose "$WORK/bad_key_and_file.json" --local --no-artifacts \
    --output "$WORK/unused.json" 2>&1 | sed -n 's/^rdesign: //p')
  if [[ $local_error == *'$.unexpected_key'* ]]; then
    refused "a bad key and a missing file (the --local error: $local_error)" "$local_error" \
      "diagnose=$WORK/bad_key_and_file.json"
  else
    bad "--local did not report the bad key first: '$local_error'"
  fi
fi
# Options with wrong values are refused naming the option, not replaced by a default.
refused "a negative rate" "--rate: must be" "diagnose=$REQUEST" --rate -5
refused "an infinite rate" "--rate: must be" "diagnose=$REQUEST" --rate inf
refused "no outstanding request allowed" "--max-outstanding: must be" "diagnose=$REQUEST" --max-outstanding 0
refused "a NaN timeout" "--timeout: must be" "diagnose=$REQUEST" --timeout nan
refused "a negative deadline" "--deadline-ms: must be" "diagnose=$REQUEST" --deadline-ms -2
kill -0 "$DAEMON_PID" 2>/dev/null && ok "rdesignd alive" || bad "rdesignd died"
checks_finish load_mix_test tail "$WORK/daemon.log"
