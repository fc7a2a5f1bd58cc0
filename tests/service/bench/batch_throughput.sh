#!/usr/bin/env bash
# rdesign batch against two rdesignd instances (one worker each) on this machine: the single-
# client throughput of each instance alone (rdesign-load, closed loop), then N jobs of the modal
# placement example (distinct verification seeds) through one `rdesign batch`; prints the batch
# throughput against the sum of the two, the client's CPU share of the run, and lost and
# duplicated ids.
#   tests/service/bench/batch_throughput.sh BUILD [JOBS] [SINGLE_REQUESTS]
set -euo pipefail
BUILD=${1:?build directory}
JOBS=${2:-1000}
SINGLE=${3:-100}
REQUEST=examples/placement_modal_min_gain.request.json
export RDESIGN_DOMAIN=${RDESIGN_DOMAIN:-$((100 + $$ % 100))}
export RDESIGN_DDS_PROFILE=${RDESIGN_DDS_PROFILE:-rdesign_udp}
work=$(mktemp -d /tmp/rdesign-batch-bench.XXXXXX)
pids=()
cleanup() { for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done; wait; rm -rf "$work"; }
trap cleanup EXIT
field() { grep -m1 "\"$1\"" | sed 's/.*: //; s/,$//'; }
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for id in bench-a bench-b; do
  "$BUILD/bin/rdesignd" --instance-id "$id" --workers 1 --log-level warn >"$work/$id.log" 2>&1 &
  pids+=($!)
done
single_sum=0
for id in bench-a bench-b; do
  "$BUILD/bin/rdesign-load" --clients 1 --requests 2 --instance "$id" \
    --request "placement=$REQUEST" >/dev/null
  rps=$("$BUILD/bin/rdesign-load" --clients 1 --requests "$SINGLE" --instance "$id" \
          --request "placement=$REQUEST" --timeout 300 | field throughput_rps)
  echo "single client, instance $id: $rps requests/s"
  single_sum=$(awk -v a="$single_sum" -v b="$rps" 'BEGIN { print a + b }')
done
base=$(tr -d '\n' <"$REQUEST")
for k in $(seq 1 "$JOBS"); do
  printf '{"id": "p%d", "kind": "placement", "request": %s}\n' "$k" \
    "$(sed "s/\"seed\": 3/\"seed\": $k/" <<<"$base")"
done >"$work/jobs.jsonl"
TIMEFORMAT='%R %U %S'
times_line=$( { time "$BUILD/bin/rdesign" batch "$work/jobs.jsonl" --output "$work/out.jsonl" \
                  --concurrency 4 --no-progress 2>"$work/batch.err" >/dev/null; } 2>&1 )
read -r wall user sys <<<"$times_line"
lines=$(wc -l <"$work/out.jsonl")
unique=$(grep -o '"id":"[^"]*"' "$work/out.jsonl" | sort -u | wc -l)
ok=$(grep -c '"status":"OK"' "$work/out.jsonl" || true)
awk -v n="$JOBS" -v wall="$wall" -v cpu="$(awk -v u="$user" -v s="$sys" 'BEGIN { print u + s }')" \
    -v sum="$single_sum" -v lines="$lines" -v unique="$unique" -v ok="$ok" 'BEGIN {
  rps = n / wall
  printf "batch: %d jobs in %.1f s = %.2f jobs/s; sum of single-client throughputs %.2f/s; ratio %.3f\n", n, wall, rps, sum, rps / sum
  printf "client CPU %.2f s = %.2f %% of the run; outcome lines %d, distinct ids %d, OK %d, lost %d, duplicated %d\n", cpu, 100 * cpu / wall, lines, unique, ok, n - unique, lines - unique
}'
for id in bench-a bench-b; do
  echo "answered by $id: $(grep -c "\"instance\":\"$id\"" "$work/out.jsonl" || true)"
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
