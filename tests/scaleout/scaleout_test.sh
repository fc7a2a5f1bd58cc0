#!/usr/bin/env bash
# Several rdesignd instances on several hosts, for real: network namespaces joined by a private
# bridge (tests/netns/netns.sh), multicast off, discovery only through a primary and a backup
# Fast DDS discovery server (deploy/multi-host/ profiles), two service hosts with one worker
# each, and a client host running rdesign-load:
#   A. requests are shared across both instances (both serve some; none lost or duplicated);
#   (B. the throughput of one instance against two is its own test, scaling_ratio_test.sh:
#      ctest scaleout_scaling_ratio_netns, asserted by default);
#   C. one service host killed (SIGKILL of everything on it) mid-run: every request answered
#      exactly once (ok = sent, lost = 0, duplicated = 0), some after a failover;
#   D. both discovery servers killed mid-run and the primary restarted: the running load loses
#      nothing, and afterwards new clients find each instance through the restarted server (one
#      load per instance, each waiting for its instance: how one short load spreads over the two
#      depends on when its clients see both, and is reported, not checked).
# Figures go to stdout as "scaleout: key=value" lines and to $RDESIGN_SCALEOUT_REPORT (JSON)
# when set. Usage: scaleout_test.sh BIN_DIR TESTS_BIN_DIR SOURCE_DIR   (exit 77 = SKIP)
set -uo pipefail
BIN=$1
TBIN=$2
SRC=$3
HERE=$(cd "$(dirname "$0")" && pwd)
REPORT_PREFIX=scaleout
source "$HERE/scaleout_hosts.sh"
scaleout_require
scaleout_make_hosts
load() {  # name args... : rdesign-load on the client host, report in $WORK/name.json
  local name=$1
  shift
  netns_exec cli timeout 200 "$LOAD" --output "$WORK/$name.json" --failover-timeout 20 --timeout 30 "$@" \
    >"$WORK/$name.out" 2>"$WORK/$name.err"
}
field() { jq -r "$2" "$WORK/$1.json" 2>/dev/null; }
replies() { cat "$@" 2>/dev/null | grep -c "event=reply"; }  # log...
replied() { (( $(replies "${@:2}") >= $1 )); }                  # count log...
reachable() {  # tag: each instance answers a new client of the client host (not a fixed wait)
  local host
  for host in svc1 svc2; do
    load "$1-$host" --clients 1 --requests 1 --instance "$host" --request "test_spin=$WORK/spin20.json"
    exactly_once "$1-$host" 1 "$host reachable from a new client ($1)"
  done
}
exactly_once() {  # name expected-count description
  local sent okc lost dup
  sent=$(field "$1" .requests) okc=$(field "$1" .ok) lost=$(field "$1" .lost) dup=$(field "$1" .duplicated)
  if [[ $sent == "$2" && $okc == "$2" && $lost == 0 && $dup == 0 ]]; then
    ok "$3: $okc/$2 answered OK, lost 0, duplicated 0"
  else
    bad "$3: sent=$sent ok=$okc lost=$lost duplicated=$dup (wanted $2 each, 0 lost/dup)"
    cat "$WORK/$1.err" "$WORK/$1.json" 2>/dev/null | tail -30
  fi
}

echo '{"spin_ms": 20, "seed": 1}' >"$WORK/spin20.json"
echo '{"spin_ms": 60, "seed": 3}' >"$WORK/spin60.json"

start_server ds1 rdesign_ds_primary
start_server ds2 rdesign_ds_backup
start_service svc1 250 info
start_service svc2 250 info
reachable start

# A. Sharing.
# Long enough (2 s of work on one worker) that the instances' status shows the load many times:
# the clients' choice does not hang on one status period.
load share --clients 4 --requests 25 --request "test_spin=$WORK/spin20.json" --verify
exactly_once share 100 "A. shared load"
s1=$(field share '.by_instance.svc1 // 0') s2=$(field share '.by_instance.svc2 // 0')
if ((s1 > 0 && s2 > 0)); then ok "A. both instances served (svc1=$s1 svc2=$s2)"; else
  bad "A. not shared: svc1=$s1 svc2=$s2"; fi
report instances 2
report hosts 5
report shared_svc1 "$s1"
report shared_svc2 "$s2"

# C. A service host dies mid-run.
replies_before=$(replies "$WORK/svc1.log")
load kill --clients 4 --requests 15 --request "test_spin=$WORK/spin60.json" &
LOAD_PID=$!
# Kill svc1 once it has answered a few requests of this run (not at a fixed time: the client's
# start-up time varies with the machine's load).
checks_wait_until 30 replied $((replies_before + 4)) "$WORK/svc1.log"
netns_kill_host svc1
wait "$LOAD_PID"
exactly_once kill 60 "C. svc1 killed mid-run"
k1=$(field kill '.by_instance.svc1 // 0') k2=$(field kill '.by_instance.svc2 // 0')
resends=$(field kill .resends)
if ((k1 > 0 && k2 > 0)); then ok "C. svc1 answered $k1 before it died, svc2 the other $k2 (resends $resends)"; else
  bad "C. svc1=$k1 svc2=$k2"; fi
report kill_requests 60
report kill_answered_svc1 "$k1"
report kill_answered_svc2 "$k2"
report kill_resends "$resends"
report kill_lost "$(field kill .lost)"
start_service svc1 250 info

# D. Both discovery servers die mid-run (once the load is being answered); the primary comes back.
replies_before=$(replies "$WORK"/svc*.log)
load dsfault --clients 2 --duration 10 --rate 10 --request "test_spin=$WORK/spin20.json" &
LOAD_PID=$!
checks_wait_until 30 replied $((replies_before + 4)) "$WORK"/svc*.log \
  || bad "D. the load was not answered before the servers were killed"
netns_kill_host ds1
netns_kill_host ds2
# Down for longer than the 3 s lease: every participant then drops the server and, when it is
# back, re-sends it all its endpoints (docs/deploy.md).
sleep 5
start_server ds1 rdesign_ds_primary
wait "$LOAD_PID"
dsent=$(field dsfault .requests)
exactly_once dsfault "$dsent" "D. discovery servers killed and the primary restarted mid-run"
reachable afterds
load afterds --clients 2 --requests 10 --request "test_spin=$WORK/spin20.json"
exactly_once afterds 20 "D. a new client after the restart"
report afterds_svc1 "$(field afterds '.by_instance.svc1 // 0')"
report afterds_svc2 "$(field afterds '.by_instance.svc2 // 0')"
report dsfault_requests "$dsent"
report dsfault_lost "$(field dsfault .lost)"

total=$((100 + 60 + dsent + 20))
report requests_served "$total"
report faults_injected 3
if [[ -n ${RDESIGN_SCALEOUT_REPORT:-} ]]; then
  (IFS=,; echo "{${REPORT[*]}}") | jq . >"$RDESIGN_SCALEOUT_REPORT"
fi
if ((FAILURES > 0)); then
  for f in "$WORK"/svc*.log; do echo "== $f"; tail -20 "$f"; done
  echo "scaleout_test: $FAILURES failure(s)"
  exit 1
fi
echo "scaleout_test: all checks passed"
