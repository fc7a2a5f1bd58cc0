#!/usr/bin/env bash
# Scale-out throughput, asserted: with CPU-bound requests, two one-worker rdesignd instances on
# two hosts serve close to twice the requests per second of one (issue 6).
#
# Hosts are network namespaces (tests/netns/netns.sh): a primary and a backup discovery server,
# svc1 and svc2 (rdesignd-scale --workers 1), and a client host running rdesign-load. Both
# instances run throughout; the configurations are
#   one: the clients address svc1 only (rdesign-load --instance svc1); svc2 stays idle,
#   two: the clients share the requests over both instances by themselves (the normal choice on
#        the announced load, no --instance),
# each a closed loop of RDESIGN_SCALING_CLIENTS (4: two per worker, so that neither waits for
# work although the clients choose on a status up to a period old; 6 gave no higher ratio and
# cost the client twice the CPU, which on 2 cores is taken from the instances) sending test_spin requests
# of RDESIGN_SCALING_SPIN_MS (100 ms of the worker thread's own CPU time: the DDS round trip,
# ~0.2 ms, is noise) for RDESIGN_SCALING_SECONDS (8 s, so that the ~0.5 s in which a new client
# matches the instances is a small part). They are measured in RDESIGN_SCALING_ROUNDS (3)
# interleaved rounds, alternating which goes first, so that a change of the machine's load during
# the test hits both; the ratio is median(two) / median(one) and must exceed
# RDESIGN_SCALEOUT_MIN_RATIO (default 1.6, i.e. 80 % parallel efficiency; measured 1.85-1.92
# with the CPU available, docs/testing.md has the distributions).
#
# Every run also reads the CPU time each rdesignd consumed (/proc/<pid>/stat), the client's
# (bash `times`), the discovery servers' and the machine's (/proc/stat: busy, steal) to report how
# much of a core each instance got, the parallel efficiency (ratio / 2), and how much CPU went to
# processes outside the test ("outside" = machine busy - instances - client - servers): on a
# 2-core machine the two instances need both cores, so whatever else runs is taken from them.
# That figure tells a busy machine from a scaling problem: when the ratio misses the threshold
# while processes outside the test used more than RDESIGN_SCALING_MAX_OUTSIDE_CORES (median over
# the "two" runs, default 0.25 of a core: with 2 - 0.25 cores minus the client's ~0.1 left to the
# instances, 1.6 is about what is left to measure) the result is INCONCLUSIVE,
# reported and exit 77 (SKIP), not a pass; RDESIGN_SCALING_STRICT=1 makes it a failure. CPU that
# the client or the servers burn counts against the test, never as "outside".
# Each run must also be answered exactly once (ok = sent, 0 lost, 0 duplicated), "one" only by
# svc1 and "two" by both.
#
# SKIP (77): fewer than 2 cores online, no namespaces (not root), binaries missing.
# Output: "scaling: key=value" lines; $RDESIGN_SCALEOUT_REPORT (JSON) when set.
# Usage: scaling_ratio_test.sh BIN_DIR TESTS_BIN_DIR SOURCE_DIR
set -uo pipefail
BIN=$1
TBIN=$2
SRC=$3
HERE=$(cd "$(dirname "$0")" && pwd)
CORES=$(getconf _NPROCESSORS_ONLN)
if ((CORES < 2)); then
  echo "SKIP: the scaling check needs at least 2 cores online (this machine has $CORES):" \
    "two one-worker instances cannot run in parallel on one core"
  exit 77
fi
REPORT_PREFIX=scaling
source "$HERE/scaleout_hosts.sh"
scaleout_require
command -v jq >/dev/null || { echo "SKIP: jq missing"; exit 77; }

MIN_RATIO=${RDESIGN_SCALEOUT_MIN_RATIO:-1.6}
ROUNDS=${RDESIGN_SCALING_ROUNDS:-3}
RUN_S=${RDESIGN_SCALING_SECONDS:-8}
CLIENTS=${RDESIGN_SCALING_CLIENTS:-4}
SPIN_MS=${RDESIGN_SCALING_SPIN_MS:-100}
MAX_OUTSIDE=${RDESIGN_SCALING_MAX_OUTSIDE_CORES:-0.25}
TICK=$(getconf CLK_TCK)

SAMPLER=""
SCALEOUT_EXIT_HOOK='[[ -n $SAMPLER ]] && kill "$SAMPLER" 2>/dev/null'
scaleout_make_hosts

daemon_pid() {  # host -> pid of its rdesignd-scale
  local pid
  for pid in $(ip netns pids "$(netns_name "$1")" 2>/dev/null); do
    [[ $(cat "/proc/$pid/comm" 2>/dev/null) == rdesignd-scale ]] && { echo "$pid"; return; }
  done
}
cpu_ticks() {  # pid -> utime+stime in clock ticks (fields 14, 15 after the "(comm)" field)
  sed 's/^.*) //' "/proc/$1/stat" 2>/dev/null | awk '{print $12 + $13}'
}
machine_ticks() {  # -> "busy steal total" over all cores (/proc/stat)
  awk '/^cpu / {busy = $2 + $3 + $4 + $7 + $8 + $9; print busy, $9, busy + $5 + $6}' /proc/stat
}
host_ticks() {  # host... -> CPU ticks of every process now on those hosts
  local host pid total=0 t
  for host in "$@"; do
    for pid in $(ip netns pids "$(netns_name "$host")" 2>/dev/null); do
      t=$(cpu_ticks "$pid")
      total=$((total + ${t:-0}))
    done
  done
  echo "$total"
}
# CPU seconds (user + sys) of this shell's finished children, from `times` redirected to a file
# (in a pipe or $(...) it would run in a subshell, whose children's times are empty).
children_seconds() { times >"$WORK/times"; }
SECONDS_AWK='{ s = 0; for (i = 1; i <= 2; ++i) { split($i, p, "m"); sub("s", "", p[2]); s += p[1] * 60 + p[2] }; print s }'
field() { jq -r "$2" "$WORK/$1.json" 2>/dev/null; }

echo "{\"spin_ms\": $SPIN_MS, \"seed\": 11}" >"$WORK/spin.json"
start_server ds1 rdesign_ds_primary
start_server ds2 rdesign_ds_backup
start_service svc1 100 warn
start_service svc2 100 warn
both_run() { PID1=$(daemon_pid svc1) PID2=$(daemon_pid svc2); [[ -n $PID1 && -n $PID2 ]]; }
checks_wait_until 30 both_run  # the warm-up below waits for them to answer
if [[ -z $PID1 || -z $PID2 ]]; then
  bad "the instances did not start (svc1 pid '$PID1', svc2 pid '$PID2')"
  cat "$WORK"/svc*.log
  exit 1
fi
# Warm-up: both instances answer (and are matched through the discovery servers) before timing.
netns_exec cli timeout 60 "$LOAD" --clients 2 --requests 4 --failover-timeout 20 --timeout 30 \
  --request "test_spin=$WORK/spin.json" --output "$WORK/warmup.json" >/dev/null 2>"$WORK/warmup.err"
echo "warm-up: by instance $(field warmup .by_instance | jq -c .)"

declare -a T_ONE T_TWO PAIR
run() {  # config round : one timed closed-loop run, its figures appended to the arrays
  local config=$1 round=$2 name="$1-$2" instance=() c1a c2a c1b c2b
  [[ $config == one ]] && instance=(--instance svc1)
  c1a=$(cpu_ticks "$PID1") c2a=$(cpu_ticks "$PID2")
  local dsa dsb cla clb
  children_seconds
  cla=$(tail -1 "$WORK/times" | awk "$SECONDS_AWK")
  dsa=$(host_ticks ds1 ds2)
  netns_exec cli timeout $((RUN_S + 60)) "$LOAD" "${instance[@]}" --clients "$CLIENTS" \
    --duration "$RUN_S" --failover-timeout 20 --timeout 30 --request "test_spin=$WORK/spin.json" \
    --output "$WORK/$name.json" >/dev/null 2>"$WORK/$name.err"
  c1b=$(cpu_ticks "$PID1") c2b=$(cpu_ticks "$PID2")
  children_seconds
  clb=$(tail -1 "$WORK/times" | awk "$SECONDS_AWK")
  dsb=$(host_ticks ds1 ds2)
  local t_exit
  t_exit=$(date +%s.%N)
  local sent okc lost dup s1 s2 tput wall
  sent=$(field "$name" .requests) okc=$(field "$name" .ok) lost=$(field "$name" .lost)
  dup=$(field "$name" .duplicated) tput=$(field "$name" .throughput_rps) wall=$(field "$name" .duration_s)
  s1=$(field "$name" '.by_instance.svc1 // 0') s2=$(field "$name" '.by_instance.svc2 // 0')
  if [[ -z $sent || $sent == null || $okc != "$sent" || $lost != 0 || $dup != 0 || $sent == 0 ]]; then
    bad "$name: sent=$sent ok=$okc lost=$lost duplicated=$dup (want every request answered OK once)"
    tail -20 "$WORK/$name.err"
    tput=0
  fi
  if [[ $config == one ]] && ((s2 != 0)); then bad "$name: svc2 served $s2 although not addressed"; fi
  if [[ $config == two ]] && ! ((s1 > 0 && s2 > 0)); then bad "$name: not shared (svc1=$s1 svc2=$s2)"; fi
  # Cores over the timed part: the client's clock (duration_s) ends ~0.35 s before it exits
  # (it waits 300 ms for late duplicates); the machine's busy ticks over that window come from the
  # sampler. The test's own processes are counted over the whole run (the instances are idle
  # outside the window; the client's start-up CPU is charged to the window, so "outside" errs low).
  local window
  window=$(awk -v end="$t_exit" -v w="$wall" 'BEGIN { end -= 0.35 }
    { ts = $1 } ts <= end - w { b0 = $2; s0 = $3; a0 = $4; t0 = ts }
    ts <= end { b1 = $2; s1 = $3; a1 = $4; t1 = ts }
    END { if (t0 > 0 && t1 > t0 && a1 > a0) print b1 - b0, s1 - s0, a1 - a0; else print "0 0 0" }' \
    "$WORK/machine.samples")
  local figures
  figures=$(awk -v t="$TICK" -v w="$wall" -v a1="$c1a" -v b1="$c1b" -v a2="$c2a" -v b2="$c2b" \
    -v cores="$CORES" -v dsa="$dsa" -v dsb="$dsb" -v cla="$cla" -v clb="$clb" \
    -v window="$window" 'BEGIN {
      split(window, m, " ");
      span = m[3] / cores / t;                      # seconds the sampled window covers
      if (span <= 0) span = w;
      svc1 = (b1 - a1) / t / w; svc2 = (b2 - a2) / t / w;
      busy = m[1] / t / span; steal = m[2] / t / span;
      client = (clb - cla) / span; servers = (dsb - dsa) / t / span;
      outside = busy - svc1 - svc2 - servers - client;
      if (outside < 0) outside = 0;
      printf "%.3f %.3f %.3f %.3f %.3f %.3f %.3f", svc1, svc2, client, servers, busy, outside, steal }')
  local f1 f2 client servers busy outside steal
  read -r f1 f2 client servers busy outside steal <<<"$figures"
  echo "scaling: run=$name throughput_rps=$tput requests=$sent svc1=$s1 svc2=$s2" \
    "svc1_cores=$f1 svc2_cores=$f2 client_cores=$client servers_cores=$servers" \
    "machine_busy_cores=$busy outside_cores=$outside steal_cores=$steal"
  RUNS+=("{\"run\": \"$name\", \"throughput_rps\": $tput, \"requests\": ${sent:-0}, \"svc1\": $s1, \"svc2\": $s2, \"svc1_cores\": $f1, \"svc2_cores\": $f2, \"client_cores\": $client, \"servers_cores\": $servers, \"machine_busy_cores\": $busy, \"outside_cores\": $outside, \"steal_cores\": $steal}")
  [[ $config == two ]] && OUTSIDE+=("$outside")
  if [[ $config == one ]]; then T_ONE+=("$tput"); else T_TWO+=("$tput"); fi
}
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

RUNS=()
OUTSIDE=()   # outside_cores of the "two" runs (when the instances need both cores)
# The machine's CPU counters every 0.2 s, for the timed windows.
(while :; do echo "$(date +%s.%N) $(machine_ticks)"; sleep 0.2; done) >"$WORK/machine.samples" &
SAMPLER=$!
for round in $(seq "$ROUNDS"); do
  if ((round % 2)); then run one "$round"; run two "$round"; else run two "$round"; run one "$round"; fi
  PAIR+=("$(jq -n "${T_TWO[-1]} / ([${T_ONE[-1]}, 1e-9] | max) * 1000 | round / 1000")")
done
m1=$(median "${T_ONE[@]}") m2=$(median "${T_TWO[@]}")
ratio=$(jq -n "$m2 / ([$m1, 1e-9] | max) * 1000 | round / 1000")
efficiency=$(jq -n "$ratio / 2 * 1000 | round / 1000")
report cores_online "$CORES"
report spin_ms "$SPIN_MS"
report clients "$CLIENTS"
report run_seconds "$RUN_S"
report rounds "$ROUNDS"
report throughput_one_rps "$(jq -n "$m1 * 100 | round / 100")"
report throughput_two_rps "$(jq -n "$m2 * 100 | round / 100")"
report round_ratios "[$(IFS=,; echo "${PAIR[*]}")]"
report scaling_ratio "$ratio"
report parallel_efficiency "$efficiency"
report min_ratio "$MIN_RATIO"
outside=$(median "${OUTSIDE[@]}")
report outside_cores_two_median "$outside"
REPORT+=("\"runs\": [$(IFS=,; echo "${RUNS[*]}")]")
echo "two one-worker instances / one: median $m2 / $m1 req/s = $ratio (rounds: ${PAIR[*]})"
INCONCLUSIVE=0
if jq -e -n "$ratio > $MIN_RATIO" >/dev/null; then
  ok "scaling ratio $ratio > $MIN_RATIO (parallel efficiency $efficiency)"
elif jq -e -n "$outside > $MAX_OUTSIDE" >/dev/null && [[ ${RDESIGN_SCALING_STRICT:-0} != 1 ]]; then
  echo "INCONCLUSIVE: scaling ratio $ratio <= $MIN_RATIO, but processes outside the test used" \
    "$outside cores (median over the 'two' runs; > $MAX_OUTSIDE): the two instances could not have" \
    "both cores. Run it on an otherwise idle machine (RDESIGN_SCALING_STRICT=1 makes this a failure)."
  INCONCLUSIVE=1
else
  bad "scaling ratio $ratio <= $MIN_RATIO (parallel efficiency $efficiency) with only $outside" \
    "cores used outside the test (client_cores, servers_cores, svc*_cores above say where it went)"
fi
if [[ -n ${RDESIGN_SCALEOUT_REPORT:-} ]]; then
  (IFS=,; echo "{${REPORT[*]}}") | jq . >"$RDESIGN_SCALEOUT_REPORT"
fi
if ((FAILURES > 0)); then
  for f in "$WORK"/svc*.log; do echo "== $f"; tail -20 "$f"; done
  echo "scaling_ratio_test: $FAILURES failure(s)"
  exit 1
fi
if ((INCONCLUSIVE)); then
  echo "SKIP: scaling ratio inconclusive on a busy machine (every other check passed)"
  exit 77
fi
echo "scaling_ratio_test: all checks passed"
