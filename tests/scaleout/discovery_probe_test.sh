#!/usr/bin/env bash
# Discovery across hosts through the Fast DDS discovery servers of deploy/multi-host/, with the
# dds_probe participant, on test hosts with multicast switched off (so discovery can only go
# through the servers):
#   1. with both servers up, a publisher on one host reaches a subscriber on another;
#   2. with the primary killed, the backup alone keeps discovery going;
#   3. with both killed, a new pair does NOT discover each other (the control: discovery really
#      goes through the servers);
#   4. a subscriber that started before the servers died is found by a new publisher after the
#      primary is restarted (a long-running participant re-registers with a restarted server).
# Usage: discovery_probe_test.sh RENDER_PROFILES DDS_PROBE   (exit 77 = SKIP)
set -uo pipefail
RENDER=$1
PROBE=$2
HERE=$(cd "$(dirname "$0")" && pwd)
source "$HERE/../netns/netns.sh"
netns_require
command -v fast-discovery-server >/dev/null || { echo "SKIP: fast-discovery-server (fastdds-tools) missing"; exit 77; }
WORK=$(mktemp -d)
NETNS_MULTICAST=0 netns_make_hosts ds1 ds2 a b c
trap 'netns_cleanup; rm -rf "$WORK"' EXIT
XML=$WORK/discovery.xml
RDESIGN_DS_PRIMARY=$(netns_addr ds1):11811 RDESIGN_DS_BACKUP=$(netns_addr ds2):11811 \
  RDESIGN_DDS_LEASE_S=4 bash "$RENDER" "$XML" /dev/null >/dev/null
FAILURES=0
start_server() {  # host profile
  netns_exec "$1" fast-discovery-server -x "$2@$XML" >>"$WORK/$1.log" 2>&1 &
  sleep 0.5
}
pair() {  # tag wait-s -> sets PUB_RC SUB_RC
  netns_exec a timeout 30 "$PROBE" sub --xml "$XML" --profile rdesign_ds_client --topic "t$1" \
    --expect "x$1" --timeout-s "$2" >"$WORK/sub$1.log" 2>&1 &
  local sub=$!
  netns_exec b timeout 30 "$PROBE" pub --xml "$XML" --profile rdesign_ds_client --topic "t$1" \
    --text "x$1" --count 2 --wait-match-s "$2" >"$WORK/pub$1.log" 2>&1
  PUB_RC=$?
  wait "$sub"
  SUB_RC=$?
}
expect() {  # description want-pub want-sub
  if [[ $PUB_RC -eq $2 && $SUB_RC -eq $3 ]]; then echo "ok: $1"; else
    echo "FAIL: $1 (pub=$PUB_RC sub=$SUB_RC, wanted $2/$3)"; FAILURES=$((FAILURES + 1)); fi
}
start_server ds1 rdesign_ds_primary
start_server ds2 rdesign_ds_backup
pair 1 10
expect "both servers up: hosts discover each other" 0 0
# A long-running subscriber on host c, before the servers die (used in step 4).
netns_exec c timeout 60 "$PROBE" sub --xml "$XML" --profile rdesign_ds_client --topic tlong \
  --expect xlong --timeout-s 45 >"$WORK/sublong.log" 2>&1 &
LONG=$!
sleep 1
netns_kill_host ds1
sleep 0.5
pair 2 10
expect "primary killed: the backup alone keeps discovery going" 0 0
netns_kill_host ds2
sleep 0.5
pair 3 5
expect "both servers killed: no discovery (control)" 3 3
start_server ds1 rdesign_ds_primary
netns_exec b timeout 30 "$PROBE" pub --xml "$XML" --profile rdesign_ds_client --topic tlong \
  --text xlong --count 2 --wait-match-s 20 >"$WORK/publong.log" 2>&1
PUB_RC=$?
wait "$LONG"
SUB_RC=$?
expect "primary restarted: a participant older than the restart is found again" 0 0
((FAILURES == 0)) || { for f in "$WORK"/*.log; do echo "== $f"; cat "$f"; done; exit 1; }
echo "discovery_probe_test: all checks passed"
