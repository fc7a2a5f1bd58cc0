#!/usr/bin/env bash
# Placement throughput of rdesignd against its worker count, all in one run and interleaved
# (the machine is shared): --workers 1 and --workers 2 with placement in helper processes, and
# --workers 2 --helper-kinds none (worker threads, Ipopt's solves serialised by the engine's
# lock). rdesign-load, closed loop, --verify (every reply compared with the local result).
#   tests/service/bench/placement_workers.sh BUILD [ROUNDS] [REQUESTS_PER_POINT] [CLIENTS]
set -euo pipefail
BUILD=${1:?build directory}
ROUNDS=${2:-3}
PER_POINT=${3:-48}
CLIENTS=${4:-4}
REQUEST=examples/placement_lab_arm.request.json
export RDESIGN_DOMAIN=${RDESIGN_DOMAIN:-$((100 + $$ % 100))}
export RDESIGN_DDS_PROFILE=${RDESIGN_DDS_PROFILE:-rdesign_udp}
field() { grep -m1 "\"$1\"" | sed 's/.*: //; s/,$//'; }
declare -A CONFIGS=([w1]="--workers 1" [w2]="--workers 2" [w2_threads]="--workers 2 --helper-kinds none")
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
printf '| round | config | req/s | p50 ms | p99 ms | lost | dup | mismatched |\n|---|---|---|---|---|---|---|---|\n'
for round in $(seq 1 "$ROUNDS"); do
  for config in w1 w2 w2_threads; do
    # shellcheck disable=SC2086
    "$BUILD/bin/rdesignd" ${CONFIGS[$config]} --log-level warn >/tmp/rdesign-pw-$$.log 2>&1 &
    pid=$!
    "$BUILD/bin/rdesign-load" --clients 1 --requests 1 --request "placement=$REQUEST" >/dev/null
    report=$("$BUILD/bin/rdesign-load" --clients "$CLIENTS" --requests $((PER_POINT / CLIENTS)) \
               --request "placement=$REQUEST" --verify --timeout 300)
    printf '| %d | %s | %s | %s | %s | %s | %s | %s |\n' "$round" "$config" \
      "$(field throughput_rps <<<"$report")" "$(field p50 <<<"$report")" \
      "$(field p99 <<<"$report")" "$(field lost <<<"$report")" \
      "$(field duplicated <<<"$report")" "$(field mismatched_results <<<"$report")"
    kill -TERM "$pid"
    wait "$pid" || true
  done
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
rm -f /tmp/rdesign-pw-$$.log
