#!/usr/bin/env bash
# The service's round trip against the transport floor: rdesign-load (closed loop) against
# rdesignd and against `rdesignd --echo` (same topics, same request and reply sizes: it answers
# with the first result it computed for the kind), at 1, 4 and 16 clients, per transport.
# Prints a Markdown table (README "The DDS service"). Usage:
#   tests/service/bench/service_vs_echo.sh [BUILD_DIR] [REQUESTS_PER_POINT]
# Each point sends max(REQUESTS_PER_POINT, clients) requests in all (default 16).
set -euo pipefail
cd "$(dirname "$0")/../../.."
BUILD=${1:-build}
PER_POINT=${2:-16}
DOMAIN=${RDESIGN_BENCH_DOMAIN:-$((100 + $$ % 100))}
export RDESIGN_DOMAIN=$DOMAIN
# Ports left in /dev/shm by SIGKILLed participants can make new ones deaf over shared memory
# (docs/service.md, Limits): clear them first.
if command -v fastdds >/dev/null; then timeout 120 fastdds shm clean >/dev/null 2>&1 || true; fi
declare -A REQUESTS=(
  [placement]=examples/placement_modal_min_gain.request.json
  [weighting]=examples/weighting_paper.request.json
)
field() { grep -m1 "\"$1\"" | sed 's/.*: //; s/,$//'; }
printf '| transport | kind | clients | service | req/s | p50 ms | p90 ms | p99 ms | max ms | lost | dup |\n'
printf '|---|---|---|---|---|---|---|---|---|---|---|\n'
for profile in rdesign_udp rdesign_shm; do
  export RDESIGN_DDS_PROFILE=$profile
  for mode in service echo; do
    args=(--workers 2 --log-level warn)
    [[ $mode == echo ]] && args+=(--echo)
    "$BUILD/bin/rdesignd" "${args[@]}" >/tmp/rdesign-bench-$$.log 2>&1 &
    pid=$!
    for kind in placement weighting; do
      # Warm-up: the echo service computes each kind once; both get discovery out of the way.
      "$BUILD/bin/rdesign-load" --clients 1 --requests 2 --request "$kind=${REQUESTS[$kind]}" >/dev/null
      for clients in 1 4 16; do
        per_client=$(((PER_POINT + clients - 1) / clients))
        report=$("$BUILD/bin/rdesign-load" --clients "$clients" --requests "$per_client" \
                   --request "$kind=${REQUESTS[$kind]}" --timeout 300 2>/tmp/rdesign-bench-$$.err) \
          || echo "rdesign-load failed: $(cat /tmp/rdesign-bench-$$.err)" >&2
        printf '| %s | %s | %d | %s | %.1f | %.1f | %.1f | %.1f | %.1f | %s | %s |\n' \
          "${profile#rdesign_}" "$kind" "$clients" "$mode" \
          "$(field throughput_rps <<<"$report")" "$(field p50 <<<"$report")" \
          "$(field p90 <<<"$report")" "$(field p99 <<<"$report")" "$(field max <<<"$report")" \
          "$(field lost <<<"$report")" "$(field duplicated <<<"$report")"
      done
    done
    kill -TERM "$pid"
    wait "$pid" || true
  done
done
rm -f /tmp/rdesign-bench-$$.log /tmp/rdesign-bench-$$.err
