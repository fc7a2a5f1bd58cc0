#!/usr/bin/env bash
# A client flooding requests gets RESOURCE_EXHAUSTED while another client is still served.
# One rdesignd (one worker, queue of 4) on loopback; the flooder (rdesign-load at 400 requests/s
# with 64 outstanding) and a polite client (closed loop, one request at a time) run together.
# Checks: the flooder is answered RESOURCE_EXHAUSTED (never lost, never silence), the service
# stays up, the polite client gets a reply to every request; with RDESIGN_FLOOD_STRICT=1 all of
# them must be OK (per-client admission, rdesignd --max-queued-per-client; strict by default,
# RDESIGN_FLOOD_STRICT=0 only reports it).
# Usage: flood_test.sh BIN_DIR TESTS_BIN_DIR
set -uo pipefail
BIN=$1 TBIN=$2
DAEMON=$TBIN/rdesignd-scale
LOAD=$BIN/rdesign-load
source "$(dirname "$0")/../lib/checks.sh"
checks_require_executables "$DAEMON" "$LOAD"
checks_local_work
export RDESIGN_DOMAIN=$((80 + $$ % 60))
"$DAEMON" --instance-id flood --workers 1 --queue-capacity 4 --log-level warn ${RDESIGN_FLOOD_DAEMON_ARGS:-} \
  >"$WORK/daemon.log" 2>&1 &
DAEMON_PID=$!
echo '{"spin_ms": 20, "seed": 5}' >"$WORK/spin.json"
"$LOAD" --clients 1 --rate 400 --max-outstanding 64 --duration 5 --timeout 60 \
  --request "test_spin=$WORK/spin.json" --output "$WORK/flood.json" >/dev/null 2>"$WORK/flood.err" &
FLOOD=$!
# The flood is on once the service refuses the flooder.
refusing() { grep -q "event=rejected" "$WORK/daemon.log"; }
checks_wait_until 30 refusing || bad "the flood never filled the queue: nothing refused"
"$LOAD" --clients 1 --requests 10 --timeout 60 --request "test_spin=$WORK/spin.json" \
  --output "$WORK/polite.json" >/dev/null 2>"$WORK/polite.err"
wait "$FLOOD"
f() { jq -r "$2" "$WORK/$1.json" 2>/dev/null; }
fs=$(f flood .requests) fre=$(f flood '.errors.RESOURCE_EXHAUSTED // 0') fok=$(f flood .ok) flost=$(f flood .lost)
ps=$(f polite .requests) pok=$(f polite .ok) pre=$(f polite '.errors.RESOURCE_EXHAUSTED // 0') plost=$(f polite .lost)
echo "flood: flooder requests=$fs ok=$fok resource_exhausted=$fre lost=$flost"
echo "flood: polite requests=$ps ok=$pok resource_exhausted=$pre lost=$plost"
((fre > 0)) && ok "the flooder got RESOURCE_EXHAUSTED ($fre of $fs)" || bad "the flooder never got RESOURCE_EXHAUSTED"
[[ $flost == 0 && $plost == 0 ]] && ok "no request lost (every refusal is a reply)" || bad "lost: flooder $flost, polite $plost"
kill -0 "$DAEMON_PID" 2>/dev/null && ok "rdesignd alive after the flood" || bad "rdesignd died"
# The polite client is always answered (OK or RESOURCE_EXHAUSTED, never silence), and served
# while the flood lasts, thanks to rdesignd's per-client admission (a client may have at most
# --max-queued-per-client requests queued or running, default a quarter of the queue). RDESIGN_FLOOD_STRICT=0 reports a miss instead of failing.
((pok + pre == ps)) && ok "the polite client got a reply to each request ($pok OK, $pre RESOURCE_EXHAUSTED)" \
  || bad "polite client: $pok OK + $pre RESOURCE_EXHAUSTED != $ps"
if [[ $pok == "$ps" ]]; then
  ok "the polite client was fully served during the flood ($pok/$ps)"
elif [[ ${RDESIGN_FLOOD_STRICT:-1} == 1 ]]; then
  bad "the polite client was not fully served during the flood ($pok/$ps OK)"
else
  echo "NOT MET: the polite client was served $pok/$ps during the flood (RDESIGN_FLOOD_STRICT=0)"
fi
flood_logs() { cat "$WORK/flood.err" "$WORK/polite.err"; tail "$WORK/daemon.log"; }
checks_finish flood_test flood_logs
