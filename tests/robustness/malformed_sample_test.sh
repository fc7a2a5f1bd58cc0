#!/usr/bin/env bash
# Bad input on the wire: a participant writes malformed samples (a payload whose encapsulation
# header is invalid, found by the IDL fuzzer: fastddsgen's deserialize() throws on it) under the
# service's own type names to its request and cancel topics. rdesignd must stay up and keep
# serving: a well-formed request afterwards is answered OK. One host, own DDS domain.
# Usage: malformed_sample_test.sh BIN_DIR TESTS_BIN_DIR SOURCE_DIR
set -uo pipefail
BIN=$1 TBIN=$2 SRC=$3
DAEMON=$TBIN/rdesignd-scale PROBE=$TBIN/dds_probe LOAD=$BIN/rdesign-load
source "$(dirname "$0")/../lib/checks.sh"
checks_require_executables "$DAEMON" "$PROBE" "$LOAD"
checks_local_work
export RDESIGN_DOMAIN=$((20 + $$ % 50))
"$DAEMON" --instance-id wire --workers 1 --log-level info >"$WORK/daemon.log" 2>&1 &
DAEMON_PID=$!
sleep 1.5
# The fuzzer's input without its selector byte: the raw serialized payload.
HEX=$(od -An -v -tx1 "$SRC/tests/fuzz/corpus/idl/bad_encapsulation_weighting.cdr" | tr -d ' \n' | cut -c3-)
send() {  # topic type
  "$PROBE" pub --domain "$RDESIGN_DOMAIN" --topic "$1" --type-name "$2" --raw-hex "$HEX" \
    --count 3 --wait-match-s 10 >"$WORK/probe.log" 2>&1
  local rc=$?
  [[ $rc -eq 0 ]] && ok "malformed samples delivered to $1 (matched the service's reader)" \
    || bad "probe on $1: exit $rc"
}
send rdesign/weighting/request rdesign::idl::WeightingRequest
send rdesign/test_spin/request rdesign::idl::GenericRequest
send rdesign/cancel rdesign::idl::Cancel
sleep 1
kill -0 "$DAEMON_PID" 2>/dev/null && ok "rdesignd alive after the malformed samples" || bad "rdesignd died"
echo '{"spin_ms": 2}' >"$WORK/spin.json"
timeout 60 "$LOAD" --clients 1 --requests 3 --timeout 20 --request "test_spin=$WORK/spin.json" \
  --output "$WORK/after.json" >/dev/null 2>"$WORK/load.err"
[[ $(jq -r .ok "$WORK/after.json" 2>/dev/null) == 3 ]] && ok "still serving: 3/3 well-formed requests OK" \
  || bad "after the malformed samples: $(cat "$WORK/after.json" "$WORK/load.err" 2>/dev/null | tail -3)"
checks_finish malformed_sample_test tail "$WORK/daemon.log"
